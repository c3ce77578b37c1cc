"""docs/parameters.md's tables are the schemas', docs/interfaces.md the topic registry's
(no drift between docs and code)."""
import os

from amb_ros.params import markdown_tables

DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'docs',
                   'parameters.md')


def test_the_parameter_tables_match_the_schemas():
    text = open(DOC).read()
    begin, end = '<!-- parameters:begin -->\n', '<!-- parameters:end -->'
    assert begin in text and end in text
    doc = text.split(begin, 1)[1].split(end, 1)[0]
    assert doc.strip() == markdown_tables().strip(), \
        'docs/parameters.md is stale: python -m amb_ros.params --write docs/parameters.md'


def test_the_interfaces_page_is_the_registry():
    from amb_ros.interfaces import interfaces_markdown
    path = os.path.join(os.path.dirname(DOC), 'interfaces.md')
    assert open(path).read() == interfaces_markdown(), \
        'docs/interfaces.md is stale: python -m amb_ros.interfaces > docs/interfaces.md'


def test_each_contract_topic_name_is_written_in_one_module():
    """The registry is the only module of amb_ros that spells a contract topic's name."""
    import glob
    import re
    from amb_ros.interfaces import TOPICS
    root = os.path.join(os.path.dirname(os.path.dirname(DOC)), 'amb_ros')
    for path in glob.glob(os.path.join(root, '**', '*.py'), recursive=True):
        if path.endswith('interfaces.py'):
            continue
        src = open(path).read()
        for t in TOPICS:
            if '/' in t.name:
                assert not re.search(r"['\"]%s['\"]" % re.escape(t.name), src), (path, t.name)


def test_the_readme_is_a_quick_start_with_the_registry_graph():
    """The README is a quick start (at most 250 lines) and its picture of the node graph
    is the registry's."""
    from amb_ros.interfaces import graph_mermaid
    path = os.path.join(os.path.dirname(os.path.dirname(DOC)), 'README.md')
    text = open(path).read()
    assert len(text.splitlines()) <= 250
    begin, end = '<!-- graph:begin -->\n', '\n<!-- graph:end -->'
    assert text.split(begin, 1)[1].split(end, 1)[0] == graph_mermaid(), \
        'README.md: the graph is stale (python -c "from amb_ros.interfaces import ' \
        'graph_mermaid; print(graph_mermaid())")'


def test_the_docs_name_only_modules_that_exist():
    """Every `amb_ros/...` path the README and docs/ name exists."""
    import glob
    import re
    root = os.path.dirname(os.path.dirname(DOC))
    for path in [os.path.join(root, 'README.md')] + glob.glob(os.path.join(root, 'docs',
                                                                            '*.md')):
        for ref in set(re.findall(r'`(amb_ros/[\w/]*(?:\.py|/))`', open(path).read())):
            assert os.path.exists(os.path.join(root, ref.rstrip('/'))), (path, ref)
