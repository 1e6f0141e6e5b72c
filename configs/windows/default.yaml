# How episodes become samples (paper sections 3.1, 3.6, 4.3), for every data source.
window: 10                # timesteps in a window (1 s at 10 Hz)
stride: 3                 # steps between consecutive window ends
horizon: 50               # steps ahead the label looks (5 s)
n_normal: 30000           # normal windows kept after subsampling (null: keep all)
feature_noise_sigma: 0.0  # extra noise on the six proximity features, offline only
                          # (docs/deviations.md); must stay 0 for episode logs
