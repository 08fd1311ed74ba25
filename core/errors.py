"""The one exception type for user mistakes (bad YAML, missing file, wrong shape or type).

The CLI turns it into a one-line error and exit code 2. Detectors never raise it for degenerate
frames: they return "no detection" with a reason instead.
"""


class WheelsimError(ValueError):
    """A user-facing error whose message says what to fix (file, field, expected value)."""
