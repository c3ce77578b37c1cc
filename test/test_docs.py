"""docs/parameters.md's tables are the schemas' (no drift between docs and code)."""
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
