# w = 1 + lam_i * C_dyn,  lam_i = lam0 (1 + eta U + rho P)   (section 3.4)
scheme: adaptive
params:
  lam0: 1.5
  alpha: 0.5
  beta: 1.0
  gamma: 1.5
  eta: 1.0
  rho: 2.0
  coef_scale: 1.0   # multiplies alpha, beta, gamma, eta, rho (section 5.9 sweep)
