"""Identification from recordings: friction and rod inertia from free swings, motor constants from steps.

Each fit returns its values with standard errors, candidates and a quality verdict; the
stages write them (``pipeline/stages/fit.py``).
"""
