"""The cascade's tolerances, in one place.

Each is relative (to the row's own bound, the level's scale or the answer's size, as its
comment says), so none depends on the robot's units.  The certificates' own tolerances are
in :mod:`wbqp.cascade.certify` and :mod:`wbqp.cascade.active_set`.
"""

#: A hard row whose relative slack at an answer is below this is active (``last.active``);
#: an unconstrained answer with every slack above it is the constrained optimum (no QP).
ACTIVE_TOL = 1e-7
#: An answer may leave a hard row by this much (relative violation) and still be returned.
VIOLATION_TOL = 1e-6
#: How far (relative to ``1 + ||x||``) the end of the cascade may be moved onto the hard
#: rows when the levels' backends left it just outside them.
RESTORE_RTOL = 1e-4
#: The contact level's rows must hold to this (relative to 1 + its largest right-hand side).
CONTACT_TOL = 1e-6
#: How many times a QP level tries the exact solve on its active set before more proximal
#: steps.
EXACT_TRIES = 3
#: Rows whose relative slack at the unconstrained solution is below this enter the QPs.
SCREEN = 1e-3
#: At most this many rounds of growing the QPs' working set of rows (then every row).
SCREEN_ROUNDS = 8
#: Lower levels may exceed a bound that the levels above hold exactly by this (relative):
#: the room the backends need to see a sliver as feasible.
WIDEN = 1e-9
#: A row whose bound lies this close to ``y = 0`` (a unit-sized level problem) passes
#: through it: the levels above hold it.
HELD = 1e-8
