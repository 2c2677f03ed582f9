"""Models in files and on the command line: the TOML model file and the CLI."""
