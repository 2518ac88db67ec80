"""The mathematical printers moved to :mod:`dl.notation` (they print syntax and decide nothing,
so they sit next to :mod:`dl.printer`, below the pipeline, where ``Expr._repr_latex_`` may use
them); this name stays for the code that imported them from here."""
from dl.notation import (  # noqa: F401
    LATEX, MATHML, UNICODE, Abbreviations, Context, Token, flatten, latex, mathml, render,
    repr_latex, sequent_latex, tex_escape, unicode,
)
