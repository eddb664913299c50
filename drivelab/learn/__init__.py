"""Learners: one module per method (es, ga, rs, cmaes, bc, ...), built from shared pieces."""
