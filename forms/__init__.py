"""The paper's equations, free of DOLFINx and PETSc: the plate (Eqs. 3-17) and heat (35-48)
forms in pure UFL, and the pointwise contact law (20-28) in numpy (batched, complex-step
safe: the contact Jacobian is its complex-step derivative)."""
