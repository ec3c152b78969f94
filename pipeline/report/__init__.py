"""The report: the paper's tables and figures, beside its published values, from the stages' files.

It reads files only (the import contracts in pyproject.toml forbid it any computing
package) and nothing imports it but the command line.
"""
