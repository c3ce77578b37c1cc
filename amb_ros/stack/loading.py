"""A whole stack YAML validated: every section, key, type and range, shared values
agreeing between nodes, and the physics built once to find what is inconsistent;
and a validated stack written back as a ROS params file."""
import os


from amb_ros.config import (ConfigError, config_error_from, load_params_file, params_for,
                            split_ros_own)
from amb_ros.errors import ParameterError, clip, short
from amb_ros.params import NODE_SCHEMAS, NODES, SHARED
from amb_ros.stack.acceptance import accept
from amb_ros.stack.builders import build_law, build_plant, build_sensors


def load_stack(path, check_gains=True):
    """Validate a whole stack YAML: {node: {param: value}} with defaults filled in.
    ``path``: one file, or a list of files applied in order (a scenario over a base).

    Unknown sections or keys, wrong types, non-finite and out-of-range values raise
    ConfigError naming the file, the key, the value and the allowed range; so do a
    shared parameter given two values for two nodes (every node must see one
    machine) and inconsistent physics (e.g. a clearance larger than the gap), found
    by building the objects. ROS's own parameters (``use_sim_time``,
    ``start_type_description_service``) are accepted, as ``ros2 param dump``
    writes them.
    """
    paths = [path] if isinstance(path, (str, os.PathLike)) else list(path)
    sections = {}
    for one in paths:                # later files override earlier ones, as ros2's
        for sec, vals in load_params_file(one).items():   # repeated --params-file does
            sections.setdefault(sec, {}).update(vals)
    where = clip(' + '.join(str(x) for x in paths))
    for sec in sections:
        if sec not in NODES and sec != '/**':
            raise ConfigError('%s: unknown node %s: allowed /**, %s' % (
                where, short(sec, 80), ', '.join(NODES)))
    for key in sections.get('/**', {}):
        owners = [n for n in NODES if key in NODE_SCHEMAS[n].entries]
        if key not in SHARED.entries and owners:
            raise ConfigError('%s: %s is a parameter of %s, not a shared one: put it under '
                              '"/**/%s: ros__parameters:" instead of "/**"' % (
                                  where, short(key, 80), ' and '.join(owners), owners[0]))
    out = {}
    seen = {}                       # shared parameter -> (node, value) first given for it
    for name in NODES:
        vals, _ = split_ros_own(params_for(sections, name), where)
        out[name] = NODE_SCHEMAS[name].validate(vals, where=where)
        for k in SHARED.entries:
            if k in vals:
                v = out[name][k]
                first = seen.setdefault(k, (name, v))
                if first[1] != v:
                    raise ConfigError(
                        '%s: %s = %s for %s but %s for %s: a shared parameter has one value '
                        'for every node (give it once, under /**)' % (
                            where, k, short(first[1]), first[0], short(v), name))
    for name in NODES:              # a shared value given in one node's section holds for all
        for k, (_, v) in seen.items():
            out[name][k] = v
    try:
        # validated, not run: its Python step (the compiled kernels load when a run steps)
        build_plant(dict(out['plant'], kernel='python'), truth=True)
        build_sensors(out['sensors'], truth=True)
        for axial, key in ((True, 'axial_controller'), (False, 'radial_controller')):
            try:
                build_law(out[key], axial)
                if check_gains:
                    accept(out[key], axial)
            except ParameterError as e:
                raise ParameterError('%s.%s' % (key, e.name), e.value, e.allowed)
    except ParameterError as e:
        raise config_error_from(e, where)
    return out


def stack_yaml(cfg, header='', sim_time=False):
    """A validated stack ({node: params}) as the text of a ROS params file: the shared
    values under ``/**``, each node's own under ``/**/<node>`` (so that it applies in
    any namespace), every value explicit; ``sim_time``: use_sim_time for all but the
    plant (which owns the clock)."""
    import yaml

    from amb_ros.params import SHARED, node_section

    class Plain(yaml.SafeDumper):          # no anchors/aliases: params files have none
        def ignore_aliases(self, data):
            return True

    def nest(flat):
        out = {}
        for k, v in flat.items():
            d = out
            parts = k.split('.')
            for part in parts[:-1]:
                d = d.setdefault(part, {})
            d[parts[-1]] = v
        return out
    shared = {k: v for k, v in cfg['plant'].items() if k in SHARED.entries}
    doc = {'/**': {'ros__parameters': nest(shared)}}
    for name in NODES:
        own = node_section(name, cfg[name])
        if name != 'plant' and sim_time:
            own['use_sim_time'] = True
        doc['/**/' + name] = {'ros__parameters': nest(own)}
    return header + yaml.dump(doc, Dumper=Plain, sort_keys=False)
