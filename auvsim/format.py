"""Identity of the auvsim HDF5 dataset format (docs/FORMAT.md), shared by the writers
(datagen, seadata) and the reader (dataset) without importing the simulator."""

FORMAT_NAME = "auvsim-dataset"
#: bumped whenever stored bytes change meaning (2: one random stream per purpose, signed DVL latency)
FORMAT_VERSION = 2
