"""The bim.json JSON Schema, installed with the engine as package data (see pyproject.toml)."""
