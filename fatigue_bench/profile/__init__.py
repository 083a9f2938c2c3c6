"""Test profiles: schema, loading with ``extends``, precise errors, physical checks."""

from .errors import InputError, Problem
from .loader import bundled_profiles, dump_profile, load_profile, locate
from .schema import Profile

__all__ = [
    "InputError",
    "Problem",
    "Profile",
    "bundled_profiles",
    "dump_profile",
    "load_profile",
    "locate",
]
