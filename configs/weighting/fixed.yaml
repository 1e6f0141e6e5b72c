# w = 1 + lam * c   (paper section 3.2)
scheme: fixed
params:
  lam: 2.0
