"""Control laws (nonlinear PD, sliding mode, PID), allocation and the firmware's voltage law."""
