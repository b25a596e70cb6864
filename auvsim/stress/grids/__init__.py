"""Stress-test grids shipped with auvsim (TOML): default (a few minutes on 2 cores) and overnight."""
