"""Offline FEM pipeline: PZT plate and stack models, validation, modal reduction."""
