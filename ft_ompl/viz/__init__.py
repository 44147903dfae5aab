"""Figures and scenes built from result objects. Nothing computational imports this package, and
its modules import their drawing libraries themselves (matplotlib for figures)."""
