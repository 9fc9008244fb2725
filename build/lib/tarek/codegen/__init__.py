"""Code generation: Pinocchio's algorithms as CasADi Functions, the closed loop as generated C."""
