"""Genome types and their variation operators, vectorised over a population array."""

from .base import ExpressedGenes, GenomeSpace
from .bits import BitSpace, bits_to_int, int_to_bits
from .reals import RealSpace
from .strings import PAD, IntSpace

__all__ = ["PAD", "BitSpace", "ExpressedGenes", "GenomeSpace", "IntSpace", "RealSpace",
           "bits_to_int", "int_to_bits"]
