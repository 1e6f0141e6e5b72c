# keep the best epoch (lowest val/loss) of each fold under checkpoints/<run>/fold_<k>/
model_checkpoint: true
