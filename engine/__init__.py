"""imitate's engine: simulation, the conversion-matrix GA, experiments and the daemon (the CLI is in ``cli``)."""
