"""Closed-loop simulation: fixed-step RK4, controller at its own rate, batch runner, metrics."""
