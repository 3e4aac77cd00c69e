# driftd, driftctl (being written)
