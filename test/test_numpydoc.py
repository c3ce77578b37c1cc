"""The public API of ``amb_ros.analysis`` documented as numpydoc: every public function,
method and class of its modules has a summary line, a ``Parameters`` section naming
each parameter, a ``Returns`` section where it returns a value, and a result dataclass
an ``Attributes`` section naming each field. Read from the source (ast): what a
reader of the code and of ``help()`` sees."""
import ast
import os
import re

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ANALYSIS = os.path.join(HERE, '..', 'amb_ros', 'analysis')
MODULES = sorted(f for f in os.listdir(ANALYSIS) if f.endswith('.py') and f != '__init__.py')


def _section(doc, title):
    """The lines of numpydoc section ``title`` of ``doc`` (None when it has none)."""
    lines = doc.split('\n')
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and set(lines[i + 1].strip()) == {'-'}:
            out = []
            for line in lines[i + 2:]:
                if line.strip() and set(line.strip()) == {'-'}:
                    out.pop()                      # the next section's title
                    break
                out.append(line)
            return out
    return None


def _named(section):
    """The names a Parameters/Attributes section documents ("a, b : float", "**kw")."""
    names = set()
    for line in section:
        if line and not line[0].isspace():
            head = line.split(' : ')[0]
            names.update(n.strip().lstrip('*') for n in head.split(','))
    return names


def _returns(fn):
    """Whether ``fn``'s own body (not its nested functions) returns a value."""
    todo = list(fn.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None:
            return True
        todo.extend(ast.iter_child_nodes(node))
    return False


def _public(module):
    tree = ast.parse(open(os.path.join(ANALYSIS, module)).read())
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith('_'):
            yield node.name, node, None
            if isinstance(node, ast.ClassDef):
                for sub in node.body:
                    if isinstance(sub, ast.FunctionDef) and not sub.name.startswith('_'):
                        yield '%s.%s' % (node.name, sub.name), sub, node


def _problems(name, node, owner):
    doc = ast.get_docstring(node)
    if not doc or not doc.split('\n')[0].strip():
        return ['%s: no summary line' % name]
    out = []
    if isinstance(node, ast.FunctionDef):
        a = node.args
        params = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
        if owner is not None and params and params[0] in ('self', 'cls') and not any(
                isinstance(d, ast.Name) and d.id == 'staticmethod' for d in node.decorator_list):
            params = params[1:]
        params += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
        if params:
            sec = _section(doc, 'Parameters')
            if sec is None:
                out.append('%s: no Parameters section' % name)
            else:
                missing = set(params) - _named(sec)
                if missing:
                    out.append('%s: Parameters does not name %s' % (name, sorted(missing)))
        if _returns(node) and _section(doc, 'Returns') is None:
            out.append('%s: returns a value but has no Returns section' % name)
    else:
        fields = [x.target.id for x in node.body if isinstance(x, ast.AnnAssign)]
        sec = _section(doc, 'Attributes') or _section(doc, 'Parameters')
        if fields and sec is None:
            out.append('%s: no Attributes section for its fields' % name)
        elif fields:
            missing = set(fields) - _named(sec)
            if missing:
                out.append('%s: Attributes does not name %s' % (name, sorted(missing)))
    return out


@pytest.mark.parametrize('module', MODULES)
def test_the_public_analysis_api_is_numpydoc(module):
    problems = [p for name, node, owner in _public(module) for p in _problems(name, node, owner)]
    assert not problems, '\n'.join(problems)


def test_the_checker_sees_a_missing_section():
    """The checks can fail: an undocumented parameter, a missing Returns."""
    src = ('def f(a, b):\n    """Summary.\n\n    Parameters\n    ----------\n    a : float\n'
           '        A.\n    """\n    return a\n')
    node = ast.parse(src).body[0]
    got = _problems('f', node, None)
    assert got == ["f: Parameters does not name ['b']",
                   'f: returns a value but has no Returns section'], got
    assert re.match(r'g: no summary', _problems('g', ast.parse('def g():\n    pass').body[0],
                                                None)[0])

