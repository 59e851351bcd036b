"""masmpc: model-agnostic sparse SDE identification and stochastic MPC (the seed's method).

This package imports nothing else of the project: it sees measurements and returns models and commands.
"""
