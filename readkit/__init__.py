"""readkit: measure whether a stylized team-based roster reads (team, class, weapon, shading style)."""
__version__ = "0.1.0"
