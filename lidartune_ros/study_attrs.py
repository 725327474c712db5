"""Names of what a study and its trials record in their attributes, for the tuning loop,
``lidartune report`` and optuna-dashboard alike (a public contract: names are kept)."""

# -- the study's attributes -------------------------------------------------------------
DEFINITION = 'definition'  # what defines the study: a rerun of another is refused
SUMMARY = 'summary'        # the study's copy of OUT/summary.json
CONTROL = 'control'        # run, pause or stop: how the tuner node steers the study
METRIC = 'metric'          # the objective's metric, e.g. kitti
UNIT = 'unit'              # its unit, e.g. %
TARGET_NODE = 'target_node'
LENGTHS = 'lengths'        # the KITTI devkit's segment lengths [m]
STEPS = 'steps'            # what a pruning step counts: training runs or scans replayed

# -- each trial's attributes ------------------------------------------------------------
BASELINE = 'baseline'        # the node's own values (trial 0 of a new study)
WARM_START = 'warm_start'    # values taken from an earlier study
WORKER = 'worker'            # host:pid of the process that ran it
FAIL_REASON = 'fail_reason'  # why it is FAIL
SCANS = 'scans'              # scans replayed
MEAN_SCAN_MS = 'mean_scan_ms'
SCAN_RATE_VIOLATION = 'scan_rate_violation'  # > 0: slower than objective.min_scans_per_s
SEQ_PREFIX = 'seq.'          # seq.NAME: the score on that run
REUSED = 'reused_runs'       # runs taken from an interrupted trial of the same values


def seq_attr(name: str) -> str:
    """The attribute holding a trial's score on run ``name``."""
    return f'{SEQ_PREFIX}{name}'


# a FAIL without a reason of ours: its worker (or the machine) stopped mid-trial and the trial
# was failed as stale; it is drawn again
LOST = 'its process stopped mid-trial (killed or lost); drawn again'


def fail_reason(user_attrs: dict) -> str:
    """Why a FAIL trial failed, from its ``user_attrs``."""
    return user_attrs.get(FAIL_REASON) or LOST
