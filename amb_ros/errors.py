"""One error type for every bad parameter, so that callers can report it in one line."""


class ParameterError(ValueError):
    """A parameter is out of its allowed range: names the parameter, value and range."""

    def __init__(self, name, value, allowed):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__('%s = %s is out of range: allowed %s' % (name, _fmt(value),
                                                                  clip(allowed, 300)))

    def __reduce__(self):               # across processes (the live sets' worker)
        return type(self), (self.name, self.value, self.allowed)


def require(name, value, ok, allowed):
    """Raise ParameterError(name, value, allowed) unless ``ok`` is true."""
    if not ok:
        raise ParameterError(name, value, allowed)
    return value


def positive(name, value):
    return require(name, value, _is_num(value) and value > 0, '> 0')


def non_negative(name, value):
    return require(name, value, _is_num(value) and value >= 0, '>= 0')


def _is_num(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return False
    return f == f and abs(f) != float('inf') and not isinstance(v, bool)


def _fmt(v):
    """Numbers as plain floats (np.float64(0.5) -> 0.5); anything else as a bounded repr."""
    if isinstance(v, (bool, int, str)) or not _is_num(v):
        return short(v)
    return repr(float(v))


def short(v, limit=80):
    """repr of a value (the text of an exception), cut to ``limit`` characters: error
    lines stay one bounded line whatever a file or a message held."""
    return clip(str(v) if isinstance(v, BaseException) else repr(v), limit)


def clip(text, limit=200):
    """Text on one line, at most ``limit`` characters."""
    text = ' '.join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + '...'
