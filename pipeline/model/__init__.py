"""Plant model: parameters, rigid-body dynamics, Karnopp friction, DC motors, angle sensor."""
