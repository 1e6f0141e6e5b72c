model_checkpoint: false
