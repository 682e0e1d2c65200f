"""The tools layer: every command but ``run`` itself, each a client of the bus or of files."""
