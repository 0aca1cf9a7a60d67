"""Data files shipped with the package (the reference boat)."""
