# How episodes become samples (paper sections 3.1, 3.6, 4.3), for every data source.
window: 10                # timesteps in a window (1 s at 10 Hz)
stride: 3                 # steps between consecutive window ends
horizon: 50               # steps ahead the label looks (5 s)
n_normal: 30000           # normal windows kept after subsampling (null: keep all)
feature_noise_sigma: 0.0  # extra noise on the six proximity features, offline only
                          # (docs/deviations.md); must stay 0 for episode logs
command: false            # also read the commands sent to the base (cmd_v, cmd_omega) and
                          # add six command-tracking features (docs/features.md)
history: 0                # steps of long history with three features over it (0: none;
                          # 50 is 5 s at 10 Hz; at least the window)
