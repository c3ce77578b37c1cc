"""Type hints on the public API of the core (``model``, ``control``, ``analysis``,
``engine``, their Protocols among them): every parameter and return of every public
function and method is annotated, and each annotation evaluates in its module (its
``TYPE_CHECKING`` imports made), so no hint names a type that does not exist. Read
from the source (ast), evaluated against the imported module."""
import ast
import importlib
import os

import pytest

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'amb_ros')
PACKAGES = ('model', 'control', 'analysis', 'engine')
MODULES = sorted('%s/%s' % (p, f) for p in PACKAGES for f in os.listdir(os.path.join(ROOT, p))
                 if f.endswith('.py') and f != '__init__.py')


def _public(tree):
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith('_'):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith('_'):
            for sub in node.body:
                if isinstance(sub, ast.FunctionDef) and not sub.name.startswith('_'):
                    yield '%s.%s' % (node.name, sub.name), sub


def _problems(module, tree, ns):
    out = []
    for name, node in _public(tree):
        a = node.args
        args = [x for x in a.posonlyargs + a.args + a.kwonlyargs +
                [x for x in (a.vararg, a.kwarg) if x is not None]
                if x.arg not in ('self', 'cls')]
        out += ['%s: %s has no type hint' % (name, x.arg) for x in args if x.annotation is None]
        if node.returns is None:
            out.append('%s: no return type' % name)
        for ann in [x.annotation for x in args] + [node.returns]:
            if ann is not None:
                try:
                    eval(ast.unparse(ann), ns)
                except Exception as e:      # noqa: BLE001 - the test reports what fails
                    out.append('%s: %s does not resolve (%s)' % (name, ast.unparse(ann), e))
    return out


@pytest.mark.parametrize('module', MODULES)
def test_the_public_core_api_is_typed_with_names_that_resolve(module):
    path = os.path.join(ROOT, module)
    tree = ast.parse(open(path).read())
    mod = importlib.import_module('amb_ros.' + module[:-3].replace('/', '.'))
    ns = dict(vars(mod))
    for node in tree.body:
        if isinstance(node, ast.If) and ast.unparse(node.test) == 'TYPE_CHECKING':
            exec(compile(ast.Module(node.body, []), module, 'exec'), ns)
    problems = _problems(module, tree, ns)
    assert not problems, '\n'.join(problems)


def test_the_check_can_fail():
    """An unannotated parameter, a missing return and a hint naming no type."""
    tree = ast.parse('def f(a, b: int) -> Nowhere:\n    pass\n\ndef g(x: int):\n    pass\n')
    got = _problems('m', tree, {'int': int})
    assert got[0] == 'f: a has no type hint', got
    assert any('Nowhere does not resolve' in p for p in got), got
    assert 'g: no return type' in got, got
