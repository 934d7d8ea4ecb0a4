"""Fluid models: equations of state, transport laws, helium tables, EOS fits."""
