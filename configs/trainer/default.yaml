# Lightning Trainer arguments (Lightning models only)
accelerator: cpu
devices: 1
deterministic: true
enable_progress_bar: true
