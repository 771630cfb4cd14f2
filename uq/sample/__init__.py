"""Samplers of the unit hypercube, one method per module (partners in :mod:`uq.analyze`)."""
