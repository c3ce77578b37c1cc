"""The house is layered one way: no module imports a layer above its own, and only the
nodes and the entry script import rclpy or message types (the core steps without ROS)."""
import ast
import glob
import os

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'amb_ros')
# lower number: lower layer; a module may import its own layer and those below
RANK = {'errors': 0, 'signals': 0, 'jit': 0, 'config': 1, 'model': 1, 'interfaces': 2,
        'analysis': 2, 'validity': 2, 'control': 3, 'bag': 3, 'cdr': 3, 'provenance': 3,
        'series': 3, 'kept': 3, 'executables': 3, 'entry': 4, 'params': 4, 'stack': 5, 'engine': 6,
        'report': 6, 'nodes': 7, 'cli.analyze': 8, 'cli.run': 8, 'cli': 8, 'layouts': 8}
ROS_ALLOWED = {'nodes', 'cli.run'}


def imports():
    """[(unit, imported unit or 'ROS', file)] of every import in amb_ros."""
    out = []
    for path in glob.glob(os.path.join(ROOT, '**', '*.py'), recursive=True):
        parts = os.path.relpath(path, ROOT).split(os.sep)
        rel = parts[0] if parts[0] != 'cli' or len(parts) < 3 else 'cli.' + parts[1]
        unit = rel[:-3] if rel.endswith('.py') else rel
        if unit == '__init__':
            continue
        for n in ast.walk(ast.parse(open(path).read())):
            names = []
            if isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom) and n.module:
                names = [n.module] + (['amb_ros.' + a.name for a in n.names]
                                      if n.module == 'amb_ros' else [])
            for m in names:
                if m.startswith('amb_ros.'):
                    seg = m.split('.')
                    out.append((unit, '.'.join(seg[1:3]) if seg[1] == 'cli' and len(seg) > 2
                                else seg[1], path))
                elif m.split('.')[0] in ('rclpy', 'rosidl_runtime_py') or \
                        m.split('.')[0].endswith('_msgs'):
                    out.append((unit, 'ROS', path))
    return out


def test_every_unit_has_a_layer():
    assert {u for u, _, _ in imports()} <= set(RANK)


def test_no_module_imports_a_layer_above_its_own():
    bad = [(u, v, os.path.relpath(p, ROOT)) for u, v, p in imports()
           if v != 'ROS' and v != u and RANK[v] > RANK[u]]
    assert not bad, bad


def test_only_the_nodes_and_the_entry_script_import_ros():
    bad = sorted({(u, os.path.relpath(p, ROOT)) for u, v, p in imports()
                  if v == 'ROS' and u not in ROS_ALLOWED})
    assert not bad, bad


def _executed(tree):
    """The nodes of ``tree`` that run: all but the bodies of ``if TYPE_CHECKING:`` (the
    type-only imports, which a type checker reads and the interpreter never runs)."""
    todo = [tree]
    while todo:
        n = todo.pop()
        yield n
        if isinstance(n, ast.If) and ast.unparse(n.test) == 'TYPE_CHECKING':
            todo.extend(n.orelse)
            continue
        todo.extend(ast.iter_child_nodes(n))


def _module_graph():
    """{module: the amb_ros modules it imports when it runs (at the top or inside a
    function; a type-only import under TYPE_CHECKING is no edge: a cycle through one
    is how a type checker sees both, never an import order)}."""
    def name(path):
        rel = os.path.relpath(path, os.path.dirname(ROOT))[:-3].replace(os.sep, '.')
        return rel[:-len('.__init__')] if rel.endswith('.__init__') else rel
    files = {name(p): p for p in glob.glob(os.path.join(ROOT, '**', '*.py'), recursive=True)}
    graph = {}
    for m, path in files.items():
        deps = set()
        for n in _executed(ast.parse(open(path).read())):
            if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith('amb_ros'):
                deps |= {n.module + '.' + a.name if n.module + '.' + a.name in files
                         else n.module for a in n.names}
            elif isinstance(n, ast.Import):
                deps |= {a.name for a in n.names if a.name.startswith('amb_ros')}
        graph[m] = {d for d in deps if d in files and d != m}
    return graph


def test_no_two_modules_import_each_other():
    """No import circle, direct or through others, lazy imports included: each module
    can be read (and loaded) after the ones it needs."""
    graph = _module_graph()
    done, path, circles = set(), [], []

    def visit(m):
        if m in path:
            circles.append(path[path.index(m):] + [m])
            return
        if m in done:
            return
        path.append(m)
        for d in sorted(graph[m]):
            visit(d)
        path.pop()
        done.add(m)
    for m in sorted(graph):
        visit(m)
    assert not circles, circles


def test_a_type_only_import_is_not_executed():
    tree = ast.parse('from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import a\n'
                     'else:\n    import b\nimport c\n')
    names = {x.names[0].name for x in _executed(tree) if isinstance(x, ast.Import)}
    assert names == {'b', 'c'}
