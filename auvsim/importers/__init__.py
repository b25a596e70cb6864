"""Real recordings in: each importer turns a vehicle's own files into the auvsim dataset format.

    pd0_format   read Teledyne RDI PD0 binary ensembles (bottom track, leaders)
    pd0_writer   write PD0 files from a dataset (worked examples, round-trip tests)
    mapping      TOML column mappings with declared units and frames
    csv          `auvsim import csv`: CSV logs with dropouts, through a mapping
    pd0          `auvsim import pd0`: a PD0 file, optionally with a reference navigation

The Snapir A-KIT layout (auvsim.importers.snapir, `auvsim import snapir`) is one shipped
mapping, mappings/snapir_akit.toml.
"""
