"""The HTML fragment shown in Jupyter styles only itself, never the page around it."""
import re

from dl.report.render import CSS, scoped_css


def _selectors(css: str) -> list[str]:
    return [s.strip() for rule in re.findall(r"([^{}]+)\{", css) for s in rule.split(",")]


def test_every_rule_of_the_fragment_style_is_inside_the_fragment():
    scoped = scoped_css(CSS, ".dl-explain")
    selectors = _selectors(scoped)
    assert len(selectors) == len(_selectors(CSS)) > 20
    assert all(s == ".dl-explain" or s.startswith(".dl-explain ") for s in selectors)
    # the page style's body rule becomes the fragment's own box, with the same declarations
    body = re.search(r"(?:^|\n)body\{([^}]*)\}", CSS).group(1)
    assert f".dl-explain{{{body}}}" in scoped


def test_selector_lists_are_scoped_one_by_one():
    assert scoped_css("h1,pre.full{x:1}", ".s") == ".s h1,.s pre.full{x:1}\n"
    assert scoped_css("body{a:b}", ".s") == ".s{a:b}\n"
