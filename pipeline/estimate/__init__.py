"""State estimation: angle, rate and acceleration from the quantised pot.

``models`` (constant-acceleration and model-aided state spaces), ``kalman``
(compiled filter and RTS smoother, checked against filterpy), ``process_noise``
(process noise by maximum likelihood), ``loop`` (steady-state gains and the
fixed-gain form the controller and firmware run), ``gains`` (those gains as one typed value, its
file's reader and writer), ``gains_header`` (their C header),
``samples``/``series`` (samples on the grid in, estimates out), ``smoothed`` (the offline
smoothed rate). Their figures of merit on simulated recordings are in ``pipeline/sim``.
"""
