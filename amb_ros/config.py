"""YAML in the ROS params-file format -> validated parameters (no ROS needed).

A file holds ``<node_name>: {ros__parameters: {...}}`` sections; ``/**`` applies to
every node. Nested dicts are flattened with dots, as ROS does
(``voronkov: {kappa: 3}`` is the parameter ``voronkov.kappa``).
"""
import os

import yaml

from amb_ros.errors import ParameterError


class ConfigError(Exception):
    """A bad config file: one line that names the file, the key and what is allowed."""


def load_params_file(path):
    """{section: {dotted.name: value}} of a ROS params file."""
    if not os.path.isfile(path):
        raise ConfigError('%s: no such config file' % path)
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        where = ' (line %d, column %d)' % (mark.line + 1, mark.column + 1) if mark else ''
        raise ConfigError('%s: malformed YAML%s: %s' % (path, where,
                                                         getattr(e, 'problem', e)))
    if not isinstance(doc, dict) or not doc:
        raise ConfigError('%s: expected a ROS params file: "<node>: {ros__parameters: '
                          '{...}}" sections' % path)
    out = {}
    for section, body in doc.items():
        if not isinstance(body, dict) or set(body) != {'ros__parameters'} or \
                not isinstance(body['ros__parameters'], dict):
            raise ConfigError('%s: section %r must hold exactly one key "ros__parameters" '
                              'with a mapping' % (path, section))
        out[str(section)] = flatten(body['ros__parameters'])
    return out


def flatten(d, prefix=''):
    flat = {}
    for k, v in d.items():
        name = prefix + str(k)
        if isinstance(v, dict):
            flat.update(flatten(v, name + '.'))
        else:
            flat[name] = v
    return flat


def params_for(sections, node_name):
    """The parameters a node sees: ``/**`` first, then its own section."""
    merged = dict(sections.get('/**', {}))
    for key in (node_name, '/' + node_name):
        merged.update(sections.get(key, {}))
    return merged


class Schema:
    """Declared parameters: name -> (default, type, check, allowed text, description).

    ``lo``/``hi`` (numbers; ``open_lo`` excludes lo) or ``choices`` build the check
    and its text; ``meta[name]`` keeps them (and ``read_only``) for ROS descriptors.
    """

    def __init__(self):
        self.entries = {}
        self.meta = {}

    def add(self, name, default, description, check=None, allowed='any', typ=None, lo=None,
            hi=None, open_lo=False, choices=None, read_only=True):
        if check is None and choices is not None:
            check, allowed = (lambda v: v in choices), ' | '.join(map(str, choices))
        elif check is None and (lo is not None or hi is not None):
            check, allowed = _range_check(lo, hi, open_lo)
        self.entries[name] = (default, typ or type(default), check, allowed, description)
        self.meta[name] = {'lo': lo, 'hi': hi, 'open_lo': open_lo, 'choices': choices,
                           'read_only': read_only}
        return self

    def unknown(self, name):
        """'unknown parameter ...' with the closest known names (same group first)."""
        import difflib
        near = difflib.get_close_matches(name, list(self.entries), n=1, cutoff=0.6)
        hint = ' (did you mean %s?)' % near[0] if near else ''
        group = name.rsplit('.', 1)[0] + '.' if '.' in name else None
        same = sorted(n for n in self.entries if group and n.startswith(group))
        known = same if same else sorted(n for n in self.entries if '.' not in n) + sorted(
            {n.split('.')[0] + '.*' for n in self.entries if '.' in n})
        return 'unknown parameter %r%s; known%s: %s' % (
            name, hint, ' in %s*' % group if same else '', ', '.join(known))

    def merged(self, *others):
        out = Schema()
        for sch in (self,) + others:
            out.entries.update(sch.entries)
            out.meta.update(sch.meta)
        return out

    def check_one(self, name, value, where='parameter'):
        """Coerce and check one value (a live ``ros2 param set``); ConfigError if bad."""
        if name not in self.entries:
            raise ConfigError('%s: %s' % (where, self.unknown(name)))
        _, typ, check, allowed, _ = self.entries[name]
        v = coerce(name, value, typ, where)
        if check is not None and not check(v):
            raise ConfigError('%s: %s = %r is out of range: allowed %s' % (where, name, v,
                                                                          allowed))
        return v

    def validate(self, values, where='config', prefix=None):
        """Apply defaults and check every value; unknown keys are errors."""
        out = {k: e[0] for k, e in self.entries.items()}
        for k, v in values.items():
            if prefix is not None and not k.startswith(prefix):
                continue
            out[k] = self.check_one(k, v, where)
        return out


def _range_check(lo, hi, open_lo):
    def check(v):
        if lo is not None and (v < lo or (open_lo and v == lo)):
            return False
        return hi is None or v <= hi
    if lo is not None and hi is not None:
        text = '%s%g, %g]' % ('(' if open_lo else '[', lo, hi)
    elif lo is not None:
        text = '%s %g' % ('>' if open_lo else '>=', lo)
    else:
        text = '<= %g' % hi
    return check, text


def coerce(name, v, typ, where):
    if typ is float and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if typ is list and isinstance(v, (list, tuple)):
        return [float(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v]
    if not isinstance(v, typ) or (typ is not bool and isinstance(v, bool)):
        hint = ''
        if typ is float and isinstance(v, str):
            try:
                float(v)
                hint = ' (YAML reads %s as a string: write it with a dot and a signed ' \
                       'exponent, e.g. 1.2e+6)' % v
            except ValueError:
                pass
        raise ConfigError('%s: %s = %r has the wrong type: expected %s%s'
                          % (where, name, v, typ.__name__, hint))
    return v


def config_error_from(e, where):
    """A ParameterError from the core, as a ConfigError naming the file."""
    if isinstance(e, ParameterError):
        return ConfigError('%s: %s' % (where, e))
    return e
