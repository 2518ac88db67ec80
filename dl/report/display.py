"""Jupyter and IPython display of ``dl``'s objects, registered from the report layer.

A verification result shows as its proof page (``text/html``, the page of ``dl explain``).  The
hook is registered with IPython's formatters *by name* (``for_type_by_name``), so the lower
layers never import the report: data flows one way, and the result class stays a plain record.
Formulas, terms, programs and sequents carry their own ``_repr_latex_`` (:mod:`dl.notation`, a
printer beside :mod:`dl.printer`) and ``_repr_pretty_`` (their ``.kyx`` text for ``text/plain``).

``import dl`` registers the hook when IPython is running; ``%load_ext dl.report.display`` does
it explicitly.
"""
from __future__ import annotations


def _result_html(result) -> str:
    from dl.report.explain import result_html
    return result_html(result)


def register(ip=None) -> bool:
    """Register the display hooks with the running IPython (or ``ip``); False if there is none."""
    if ip is None:
        try:
            from IPython import get_ipython
        except ImportError:
            return False
        ip = get_ipython()
    if ip is None:
        return False
    html = ip.display_formatter.formatters["text/html"]
    html.for_type_by_name("dl.pipeline.results", "EntryResult", _result_html)
    return True


def load_ipython_extension(ip) -> None:     # %load_ext dl.report.display
    register(ip)
