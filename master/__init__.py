"""Co-simulation master, command-line interface, results and analysis."""
