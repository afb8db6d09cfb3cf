"""The planner's settings: the constants its steps use."""

#: Nodes after each joint that pull on it in the forward pass, and the tip's extra weights tried
#: in turn. Each is needed somewhere (the Float Arm in free space): with weight 4 a coiled arm
#: uncoils to full reach while with 0 it stalls short of it; with 0 a straight arm retracts
#: along its own line, while with 4 (or 0.5) it does not move at all.
PULL_WINDOW = 4
TIP_WEIGHTS = (0.0, 4.0)
#: IK variants tried for each tip velocity and step length, in turn: (tip weight, relaxation of
#: the seed). A relaxation ``k > 0`` starts the iterations from ``q`` with joint ``j`` (of ``n``)
#: scaled by ``1 - k (j + 1) / n`` (the chain straightened towards its tip), ``k < 0`` likewise
#: ramped towards the base; clipped to the step's range. From ``q`` itself FABRIK's passes tighten
#: a coiled arm whose joints sit at their limits (on the wrapped Float Arm the tip stalls short
#: of the point in front of the opening with every joint of the curl at its limit); from a seed
#: relaxed towards the tip it reaches that point, with the slack moved to a curl by the base.
VARIANTS = ((0.0, 0.0), (4.0, 0.0), (0.0, 0.1), (4.0, 0.25), (0.0, -0.1), (4.0, -0.25))
#: Warm start: a step's IK without relaxation starts from a prediction instead of the step's
#: start when the prediction's tip is within this fraction of the tip's distance to the step's
#: target (0: never); see :meth:`Run.warm_start` and ``docs/algorithm.md``.
WARM_RATIO = 0.2
#: Whether a step first tries the usual path in one compiled call
#: (:mod:`vofabrik.planning.fast_step`; the same result, bit for bit, as without it).
FAST = True
#: Extra clearance the tip's VO keeps, as a fraction of the last link's length [m/m] (the
#: longest link's, 0.29 m, blocked the 6-joint arm's tip from swinging round a sphere that the
#: wrist clears easily; on a snake the two are the same length).
BERTH = 0.5
#: Tip-step fractions tried in turn when a step fails its check.
STEP_SCALES = (1.0, 0.5, 0.25)
#: A goal is blocked after this many steps without 1 mm of progress.
STALL_STEPS = 25
#: The IK of a step stops this close to the step's tip target [m] (the next step corrects the
#: rest; goals have their own tolerance).
STEP_TOLERANCE = 1e-3
#: FABRIK iterations per try of a step.
STEP_ITERATIONS = 30
#: A try of a step gives up after this many passes in a row that leave its best safe
#: configuration as it was, once it has one (the next variant or step length is tried; see
#: ``vofabrik.ik.vo._iterate`` and ``docs/algorithm.md``).
STEP_STUCK = 15
#: Largest point motion between checked sub-steps [m].
RESOLUTION = 0.002
#: The IK phase considers the spheres within this distance of the arm at the step's start [m]
#: (a sphere farther away is still caught by the motion check, which prunes exactly).
NEAR = 0.3
#: Tip velocities tried per step (the truncated-VO choice first, then the next closest).
CANDIDATES = 6
#: Further tip velocities tried that waive the berth (in openings narrower than the berth).
CANDIDATES_NO_BERTH = 2
#: Weight of the orientation's pulls in an oriented step's IK (see ``vo_orient``).
ORIENT_WEIGHT = 4.0
#: Cell side of the grid over the static spheres [m].
GRID_CELL = 0.1
#: Largest gap between the spheres that cover a moving sphere's sweep over a step [m].
SWEEP_SPACING = 0.02
#: With ``relieve``: a variant replaces the first that passes only if it makes at least this
#: fraction of its progress towards the goal.
RELIEF_PROGRESS = 0.9
#: The step solvers :func:`plan` takes (``solver=``): differential IK first, VO-FABRIK where
#: it does better on a straight chain (``auto``); or either one alone.
SOLVERS = ("auto", "diffik", "vo-fabrik")
#: A differential-IK step that makes this share of the tip step it asked for is taken as it is.
ACCEPT = 0.5
#: Whether a differential-IK step aims where the tip's truncated VO points (else straight).
TIP_VO = True
#: With a sensor, the differential-IK step's extra berth as a share of the voxel side: a fresh
#: frame's cover can shift by up to a voxel where a point crosses a cell boundary.
SENSED_BERTH = 0.3
#: Steps without 1 mm of progress after which the stall search runs (once per goal).
SEARCH_AFTER = 8
