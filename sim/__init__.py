"""Software side of trinocular: the numpy model, scenes, simulation drivers and the CLI."""
