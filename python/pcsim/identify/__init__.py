"""Identification: fit free parameters, within bounds that say what they rest on, so that a
study's runs reproduce measured or published statistics (``pcsim identify``)."""

from .run import run_identification
from .search import Box, Search, identifiability
from .spec import Identification, load_identification

__all__ = ["Box", "Identification", "Search", "identifiability", "load_identification",
           "run_identification"]
