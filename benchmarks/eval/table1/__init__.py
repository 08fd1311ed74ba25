"""Table I evaluation: what counts as a correctly classified ramp frame (docs/scoring.md).

``config`` holds the frozen :class:`ScoringRules`; ``observe`` what the noisy sensor returned of
each true ramp; ``match`` the per-pair judgement (detection against truth ramp); ``metrics`` the
frame score. :mod:`benchmarks.scoring` re-exports the public names and the runner's entry point.
"""

from benchmarks.eval.table1.config import ScoringRules  # noqa: F401
from benchmarks.eval.table1.match import PairJudgement, judge_pair  # noqa: F401
from benchmarks.eval.table1.metrics import OUTCOMES, REASONS, FrameScore, score_frame  # noqa: F401
from benchmarks.eval.table1.observe import ObservedRamp, observe_ramp  # noqa: F401
