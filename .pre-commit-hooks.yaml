# Use the dl verifier as a pre-commit gate in another repository:
#   repos:
#     - repo: <url of this repository>
#       rev: <tag or commit>
#       hooks:
#         - id: dl-verify
#
# The hook runs when a commit touches a model or a Python file (a proof script, or a helper
# one loads) outside models/open/, and verifies what `dl verify --changed HEAD` selects: every
# model whose .kyx, proof script or anything that script read differs from HEAD (what is about
# to be committed: pre-commit stashes what is not staged).  Run it from the folder that holds
# models/ (the top of the repository, or a project inside it: see docs/ci.md).
- id: dl-verify
  name: dl verify (prove the dL models a commit changes)
  description: Fails the commit when a .kyx model, or a proof script it depends on, stops being provable (models/open/ is not part of the gate).
  entry: dl verify --changed HEAD --quiet
  language: python
  files: \.(kyx|kya|key|py)$
  exclude: (^|/)models/open/
  pass_filenames: false
  require_serial: true
