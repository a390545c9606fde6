"""The README is a front door: short, free of commit hashes, and its links (and docs') hold."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = ROOT / 'README.md'
README_LIMIT_BYTES = 15_000

COMMIT_LIKE = re.compile(r'`[0-9a-f]{7,40}`')
"""A commit hash as the old README quoted them: 7-40 hex digits in backticks."""

LINK = re.compile(r'\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')
"""A markdown link or image: the target in group 1."""


def _pages():
    return [README, *sorted((ROOT / 'docs').rglob('*.md'))]


def _relative_targets(text):
    for target in LINK.findall(text):
        if re.match(r'^[a-z][a-z0-9+.-]*:', target) or target.startswith('#'):
            continue  # a URL (http:, mailto: ...) or an anchor in the same page
        yield target.split('#', 1)[0]


def test_readme_is_at_most_15000_bytes():
    size = len(README.read_bytes())
    assert size <= README_LIMIT_BYTES, f'README.md is {size} bytes; move detail to docs/'


def test_readme_quotes_no_commit_hash():
    found = COMMIT_LIKE.findall(README.read_text())
    assert not found, f'commit-hash-like tokens in README.md: {found}'


def test_link_pattern_finds_links_and_images():
    text = 'see [a](docs/a.md#x), ![p](img/p.png "t"), [u](https://e.org) and [s](#here)'
    assert list(_relative_targets(text)) == ['docs/a.md', 'img/p.png']


def test_every_relative_link_points_at_a_file_that_exists():
    broken = []
    for page in _pages():
        for target in _relative_targets(page.read_text()):
            if not (page.parent / target).exists():
                broken.append(f'{page.relative_to(ROOT)}: {target}')
    assert not broken, 'broken links:\n' + '\n'.join(broken)
