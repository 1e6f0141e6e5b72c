# unweighted training (every sample weight 1)
scheme: none
params: {}
