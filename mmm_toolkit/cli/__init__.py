"""The `mmm` command line: thin commands over the library."""
