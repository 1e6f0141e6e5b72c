# one TensorBoard run per fold under <run folder>/tensorboard/fold_<k>
enabled: true
