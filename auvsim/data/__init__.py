"""Datasets: the HDF5 schema, generation configs and presets, the generator, the reader, windows and labels."""
