# Lightning Trainer arguments (Lightning models only)
accelerator: cpu
devices: 1
deterministic: true
enable_progress_bar: null   # null: the bar on a terminal, none in a log (one line per fold)
