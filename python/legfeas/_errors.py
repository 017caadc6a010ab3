"""The exceptions of legfeas (defined in Python so that one can be a ValueError too)."""


class Error(Exception):
    """Base of every legfeas exception.

    Numerical outcomes (an empty region, IK out of reach, a solver failure) are never
    exceptions: they are the ``status`` of the object returned.
    """


class InputError(Error, ValueError):
    """Bad input, rejected before any work: the message names the key path and the fix,
    as ``legfeas eval`` says it (e.g. ``feet.lf.mu: -0.2 is below 0; give ...``)."""
