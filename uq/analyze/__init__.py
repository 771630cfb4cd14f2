"""Analyses of model outputs, one method per module (partners in :mod:`uq.sample`)."""
