"""State estimation: angle, rate and acceleration from the quantised pot.

``models`` (constant-acceleration and model-aided state spaces), ``kalman``
(compiled filter and RTS smoother, checked against filterpy), ``tune``
(process noise by maximum likelihood), ``loop`` (steady-state gains and the
fixed-gain form the controller and firmware run), ``header`` (the C header),
``recording``/``series`` (CSV in, estimates out), ``evaluate`` and ``figures``.
"""
