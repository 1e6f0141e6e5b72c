# the paper's standard configuration: balance the two classes, ignore severity
scheme: class_balanced
params: {}
