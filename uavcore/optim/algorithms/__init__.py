"""One module per optimizer; each registers itself (see :mod:`uavcore.optim.registry`)."""
