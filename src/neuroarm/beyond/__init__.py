"""Beyond both studies: checks of evolved controllers outside the kinematic simulator."""
