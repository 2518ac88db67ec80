"""``dl serve``: an interactive proof explorer in a local web page (Starlette + uvicorn).

:mod:`dl.serve.command` is the command line, :mod:`dl.serve.app` the web app,
:mod:`dl.serve.check` re-verifies an edited model through the pipeline (the verdict step
decides, never the server), :mod:`dl.serve.fields` the proof script's formulas a student may
edit, :mod:`dl.serve.steps` steps a proof rule by rule through the kernel, and
:mod:`dl.serve.page` is the page.
"""
