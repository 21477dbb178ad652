"""imitate's engine: simulation, the conversion-matrix GA, experiments, the daemon and the CLI."""
