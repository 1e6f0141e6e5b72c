# w = 1 + lam * C_dyn,  C_dyn = c (1 + alpha V + beta U + gamma P)   (section 3.3)
scheme: dynamic
params:
  lam: 2.0
  alpha: 0.5
  beta: 1.0
  gamma: 1.5
  coef_scale: 1.0   # multiplies alpha, beta, gamma (section 5.9 sweep)
