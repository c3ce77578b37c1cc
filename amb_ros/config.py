"""YAML in the ROS params-file format -> validated parameters (no ROS needed).

A file holds ``<node>: {ros__parameters: {...}}`` sections; ``/**`` applies to every
node. A node's section may be keyed as ROS matches it under any namespace:
``plant``, ``/plant``, ``/**/plant`` or ``/<namespace>/plant`` (what ``ros2 param
dump`` writes). Nested dicts are flattened with dots, as ROS does
(``voronkov: {kappa: 3}`` is the parameter ``voronkov.kappa``).

Every input is bounded before it is expanded: the file's size, its nesting depth,
UTF-8 only, no YAML aliases (rcl's own parser has none; they are how an alias bomb
expands), no duplicated keys (YAML would silently keep the last). Every refusal is
one bounded line: ``<where>: <name> = <value> <what is wrong>: allowed <range>``.
"""
import array
import codecs
import math
import os

import yaml

from amb_ros.errors import ParameterError, clip, short

MAX_BYTES = 1 << 20          # a params file larger than 1 MiB is refused unread
MAX_DEPTH = 32               # nesting of mappings and sequences
MAX_MESSAGE = 600            # characters of one error line
# Parameters every ROS 2 Jazzy node has: accepted in any section (``ros2 param dump``
# writes them), checked for their type, never passed to a node's schema.
ROS_OWN = {'use_sim_time': bool, 'start_type_description_service': bool}


class ConfigError(Exception):
    """A bad config file or parameter: one bounded line naming where, the key and what
    is allowed."""

    def __init__(self, message):
        message = ' '.join(str(message).split())
        if len(message) > MAX_MESSAGE:
            message = message[:MAX_MESSAGE - 3] + '...'
        super().__init__(message)


# ------------------------------------------------------------------ reading

class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicated mapping keys (YAML keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, 'a key must be a plain value', key_node.start_mark)
            if key in seen:
                raise _Duplicate(key, seen[key], key_node.start_mark.line + 1)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


class _Duplicate(Exception):
    def __init__(self, key, first, line):
        super().__init__(key, first, line)
        self.key, self.first, self.line = key, first, line


def read_yaml(path):
    """The YAML document of ``path`` after the bounds of the module docstring."""
    where = clip(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ConfigError('%s: no such config file' % where) from None
    except OSError as e:
        raise ConfigError('%s: cannot read the config file: %s' % (where, e.strerror)) from None
    if os.path.isdir(path):
        raise ConfigError('%s: is a directory, not a config file' % where)
    if st.st_size > MAX_BYTES:
        raise ConfigError('%s: %d bytes is too large for a params file: allowed <= %d bytes'
                          % (where, st.st_size, MAX_BYTES))
    try:
        with open(path, 'rb') as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ConfigError('%s: cannot read the config file: %s' % (where, e.strerror)) from None
    if len(data) > MAX_BYTES:
        raise ConfigError('%s: too large for a params file: allowed <= %d bytes'
                          % (where, MAX_BYTES))
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE, codecs.BOM_UTF32_LE,
                        codecs.BOM_UTF32_BE)):
        raise ConfigError('%s: the file is UTF-16/32: save it as UTF-8' % where)
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as e:
        raise ConfigError('%s: not UTF-8 text (byte 0x%02x at offset %d): save it as UTF-8'
                          % (where, data[e.start], e.start)) from None
    if '\x00' in text:
        raise ConfigError('%s: contains a NUL character: not a text file' % where)
    try:
        depth = 0
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(ev, yaml.AliasEvent):
                raise ConfigError('%s: YAML aliases (*%s, line %d) are not supported in a '
                                  'params file: write the values out' % (
                                      where, clip(ev.anchor, 40), ev.start_mark.line + 1))
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ConfigError('%s: nested deeper than %d levels (line %d)'
                                      % (where, MAX_DEPTH, ev.start_mark.line + 1))
            elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        return yaml.load(text, Loader=_StrictLoader)
    except _Duplicate as d:
        raise ConfigError('%s: key %s appears twice (lines %d and %d): YAML would keep only '
                          'the second' % (where, short(d.key, 80), d.first, d.line)) from None
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        at = ' (line %d, column %d)' % (mark.line + 1, mark.column + 1) if mark else ''
        raise ConfigError('%s: malformed YAML%s: %s' % (
            where, at, clip(getattr(e, 'problem', None) or e))) from None
    except (ValueError, OverflowError, RecursionError) as e:
        raise ConfigError('%s: a value cannot be read: %s' % (where, clip(e))) from None


def section_node(key):
    """The node name a params-file section key applies to ('/**' for every node), or
    None if the key is no node pattern ROS would match by name.

    ``plant``, ``/plant``, ``/**/plant`` and ``/ns/.../plant`` name node ``plant``."""
    if not isinstance(key, str) or not key:
        return None
    if key == '/**':
        return '/**'
    parts = key.split('/')
    name = parts[-1]
    if not name.replace('_', 'a').isalnum() or name[0].isdigit():
        return None
    head = parts[:-1]
    if head and head[0] == '':
        head = head[1:]
    elif head:
        return None                         # 'ns/plant' without the leading slash
    if head == ['**']:
        return name
    if all(t and t.replace('_', 'a').isalnum() and not t[0].isdigit() for t in head):
        return name
    return None


def load_params_file(path):
    """{section: {dotted.name: value}} of a ROS params file, keyed by node name
    ('/**' for the shared section); two sections of one node are refused."""
    doc = read_yaml(path)
    where = clip(path)
    if not isinstance(doc, dict) or not doc:
        raise ConfigError('%s: expected a ROS params file: "<node>: {ros__parameters: '
                          '{...}}" sections' % where)
    out, keys = {}, {}
    for section, body in doc.items():
        if not isinstance(body, dict) or set(body) != {'ros__parameters'} or \
                not isinstance(body['ros__parameters'], dict):
            raise ConfigError('%s: section %s must hold exactly one key "ros__parameters" '
                              'with a mapping' % (where, short(section, 80)))
        node = section_node(section)
        if node is None:
            raise ConfigError('%s: section %s is not a node name (write /**, plant, /plant, '
                              '/**/plant or /<namespace>/plant)' % (where, short(section, 80)))
        if node in out:
            raise ConfigError('%s: sections %s and %s both configure node %s: merge them into '
                              'one' % (where, short(keys[node], 80), short(section, 80), node))
        keys[node] = section
        out[node] = flatten(body['ros__parameters'])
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
    merged.update(sections.get(node_name, {}))
    return merged


def split_ros_own(values, where):
    """(values without ROS's own parameters, {ros parameter: value}); their types
    checked."""
    own, rest = {}, {}
    for k, v in values.items():
        if k in ROS_OWN:
            if not isinstance(v, ROS_OWN[k]):
                raise ConfigError('%s: %s = %s has the wrong type: expected %s' % (
                    where, k, short(v), ROS_OWN[k].__name__))
            own[k] = v
        else:
            rest[k] = v
    return rest, own


# ------------------------------------------------------------------ schema

# the spellings YAML 1.1 reads as a boolean
_YAML_BOOLS = {True: ('true', 'on', 'yes', 'y'), False: ('false', 'off', 'no', 'n')}


class Schema:
    """Declared parameters: name -> (default, type, check, allowed text, description).

    ``lo``/``hi`` (numbers; ``open_lo`` excludes lo) or ``choices`` build the check
    and its text; ``meta[name]`` keeps them (and ``read_only``) for ROS descriptors.
    Numbers (and the numbers of a list) must be finite: NaN and inf never pass.
    """

    def __init__(self):
        self.entries = {}
        self.meta = {}

    def add(self, name, default, description, check=None, allowed='any finite number',
            typ=None, lo=None, hi=None, open_lo=False, choices=None, read_only=True,
            max_len=4096):
        if check is None and choices is not None:
            check, allowed = (lambda v: v in choices), ' | '.join(map(str, choices))
        elif check is None and (lo is not None or hi is not None):
            check, allowed = _range_check(lo, hi, open_lo)
        typ = typ or type(default)
        if typ is bool and allowed == 'any finite number':
            allowed = 'true | false'
        if typ is str:
            base = check
            check = (lambda v: len(v) <= max_len and (base is None or base(v)))
            if allowed == 'any finite number':
                allowed = 'a string of at most %d characters' % max_len
        self.entries[name] = (default, typ, check, allowed, description)
        self.meta[name] = {'lo': lo, 'hi': hi, 'open_lo': open_lo, 'choices': choices,
                           'read_only': read_only}
        return self

    def unknown(self, name):
        """'unknown parameter ...' with the closest known names (same group first)."""
        import difflib
        near = difflib.get_close_matches(str(name), list(self.entries), n=1, cutoff=0.6)
        hint = ' (did you mean %s?)' % near[0] if near else ''
        name = str(name)
        group = name.rsplit('.', 1)[0] + '.' if '.' in name else None
        same = sorted(n for n in self.entries if group and n.startswith(group))
        known = same if same else sorted(n for n in self.entries if '.' not in n) + sorted(
            {n.split('.')[0] + '.*' for n in self.entries if '.' in n})
        if len(known) > 24:
            known = known[:24] + ['...']
        return 'unknown parameter %s%s: allowed %s' % (
            short(name, 80), hint, ('the names in %s*: ' % group if same else '') +
            ', '.join(known))

    def merged(self, *others):
        out = Schema()
        for sch in (self,) + others:
            out.entries.update(sch.entries)
            out.meta.update(sch.meta)
        return out

    def check_one(self, name, value, where='parameter'):
        """Coerce and check one value (a file's or a live ``ros2 param set``'s);
        ConfigError in the one form of the module docstring if bad."""
        if name not in self.entries:
            raise ConfigError('%s: %s' % (where, self.unknown(name)))
        default, typ, check, allowed, _ = self.entries[name]
        strings = typ is list and bool(default) and isinstance(default[0], str)
        if typ is str and isinstance(value, bool):
            value = self._choice_of_bool(name, value)
        try:
            v = coerce(name, value, typ, where, strings)
        except ConfigError as e:
            raise ConfigError('%s: allowed %s' % (e, allowed)) from None
        if not finite(v):
            raise ConfigError('%s: %s = %s is not a finite number: allowed %s'
                              % (where, name, short(v), allowed))
        if check is not None and not check(v):
            raise ConfigError('%s: %s = %s is out of range: allowed %s' % (where, name,
                                                                          short(v), allowed))
        return v

    def _choice_of_bool(self, name, value):
        """The string choice a YAML boolean stands for: YAML 1.1 (PyYAML, ``ros2 param
        set``, rcl's params files) reads an unquoted off/on/yes/no/true/false as a
        boolean, so ``unbalance.mode: off`` arrives as False and means 'off'."""
        spelled = _YAML_BOOLS[bool(value)]
        hits = [c for c in self.meta[name].get('choices') or () if str(c).lower() in spelled]
        return hits[0] if len(hits) == 1 else value

    def validate(self, values, where='config', prefix=None):
        """Apply defaults and check every value; unknown keys are errors."""
        out = {k: e[0] for k, e in self.entries.items()}
        for k, v in values.items():
            if prefix is not None and not k.startswith(prefix):
                continue
            out[k] = self.check_one(k, v, where)
        return out


def finite(v):
    """False for NaN/inf, or a list holding one; True for any other value."""
    if isinstance(v, float):
        return math.isfinite(v)
    if isinstance(v, list):
        return all(finite(x) for x in v)
    return True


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


def coerce(name, v, typ, where, strings=False):
    """An int given for a float becomes the float (the parameter keeps its type); a
    list is of numbers, or of strings (``strings``)."""
    if typ is list and v is None:
        v = []                       # rcl reads a params file's [] as "not set"
    if typ is list and strings and isinstance(v, (list, tuple)):
        if not all(isinstance(x, str) and len(x) <= 1024 for x in v) or len(v) > 1000:
            raise ConfigError('%s: %s = %s has the wrong type: expected a list of strings'
                              % (where, name, short(v)))
        return list(v)
    if typ is float and isinstance(v, int) and not isinstance(v, bool):
        try:
            return float(v)
        except OverflowError:
            raise ConfigError('%s: %s = %s is not a finite number' % (where, name,
                                                                     short(v))) from None
    if typ is list and isinstance(v, (list, tuple, array.array)):
        out = []
        for x in v:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ConfigError('%s: %s = %s has the wrong type: expected a list of numbers'
                                  % (where, name, short(v)))
            out.append(coerce(name, x, float, where))
        return out
    if not isinstance(v, typ) or (typ is not bool and isinstance(v, bool)):
        hint = ''
        if typ is float and isinstance(v, str):
            try:
                x = float(v)
                hint = ' (YAML reads %s as a string: write it with a dot and a signed ' \
                       'exponent, e.g. 1.2e+6)' % clip(v, 40) if math.isfinite(x) else \
                    ' (NaN and infinity are never accepted)'
            except ValueError:
                pass
        raise ConfigError('%s: %s = %s has the wrong type: expected %s%s'
                          % (where, name, short(v), typ.__name__, hint))
    return v


def config_error_from(e, where):
    """A ParameterError from the core, as a ConfigError naming the file or node."""
    if isinstance(e, ParameterError):
        return ConfigError('%s: %s' % (where, e))
    return e
