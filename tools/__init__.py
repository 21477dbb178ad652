"""Build tools run from a checkout, not part of the installed package: ``python -m tools.library_build``
regenerates the motion library (``motions/library/``) from its sources."""
