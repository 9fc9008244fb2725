"""The applications on top of the library: the command line, animation, the reproduction report."""
