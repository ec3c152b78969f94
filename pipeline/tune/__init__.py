"""Robust retuning of the laws on the identified model: Monte Carlo cost, gain search, region of attraction."""
