"""Identification, estimation, control and reporting for the two-reaction-wheel pendulum."""

__version__ = "0.1.0"
