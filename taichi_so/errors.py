"""Error types: every bad input is reported in one line naming the file or field and what is allowed."""


class TaichiSOError(ValueError):
    """Base class of this package's input errors."""


class BodyError(TaichiSOError):
    """A body description is malformed."""


class ParamError(TaichiSOError):
    """A parameter name, value or array shape is not allowed."""


class SnapshotError(TaichiSOError):
    """A snapshot or log file does not fit the simulation it is loaded into."""
