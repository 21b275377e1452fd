"""Shared-weight and independent DQN (PyTorch, vectorised with SuperSuit)."""
