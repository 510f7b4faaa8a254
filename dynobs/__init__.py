"""dynobs: dynamic observers of noise amplifiers (Guzmán Iñigo, Sipp & Schmid, JFM 2014)."""

from .version import __version__

__all__ = ["__version__"]
