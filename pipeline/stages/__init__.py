"""The ``rwp`` sub-commands, one module each: parse the arguments, compose the parameters
(``common.compose_params``: defaults < params file < identified < override files < options
< ``--set``), call one package function, write the outputs as one set.
"""
