"""trms: reference model of the Twin Rotor MIMO System (TRMS)."""

__version__ = "0.1.0"
