"""Neighbour search shared by the SPH solver and the coupler: the cell grid and its cell list
(particles sorted by cell, per-cell offsets), the one walk over the cells around a point, and
the Wendland kernel that weighs neighbours."""
