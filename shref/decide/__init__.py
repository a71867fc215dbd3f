"""Decisions: which SH order is enough (recommend), and regression gates for CI (gate).

``shref.gate.run("gates.toml")`` runs a gate file from Python; ``shref.decide.testing``
puts gates inside a user's pytest suite.
"""

from . import gate
from .recommend import Recommendation, recommend

__all__ = ["gate", "recommend", "Recommendation"]
