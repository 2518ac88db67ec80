# A composite GitHub Action: install dl from this action's own checkout and run `dl verify`
# with a JUnit report.  In a workflow:
#
#   - uses: actions/checkout@v4
#     with: { fetch-depth: 0 }        # only for --changed REV: it needs REV in the clone
#   - uses: <owner>/<this repository>@<tag or commit>
#     with:
#       targets: models/*.kyx         # names, .kyx paths, folders or glob patterns
#       junit: dl.xml
#
# The step fails exactly when `dl verify` does: exit 1 when an entry is open or refuted,
# 2 for bad input (see docs/ci.md).  The proof cache (~/.cache/dl-verify: answers, the
# records of what proof scripts read, and the key) is kept between runs with actions/cache
# unless `cache: false`.  Runs on Linux and macOS runners (bash).
name: dl verify
description: Prove differential dynamic logic (.kyx) models through the dl kernel and write a JUnit report.
author: dl
branding:
  icon: check-circle
  color: green

inputs:
  targets:
    description: >-
      What to verify: model names, .kyx paths, folders (`models/`: their .kyx files) or glob
      patterns (`models/*.kyx`, expanded by dl, not by the shell), separated by spaces or
      newlines, as on the `dl verify` command line.  The default, --all, proves every model in
      models/.  `--changed origin/main` proves only what changed: it needs the history
      (actions/checkout with `fetch-depth: 0`).
    required: false
    default: --all
  python-version:
    description: Python version to install dl into (3.10 or later).
    required: false
    default: "3.11"
  junit:
    description: Where to write the JUnit XML report (one test case per entry).
    required: false
    default: dl-junit.xml
  args:
    description: >-
      Further `dl verify` options, e.g. `--jobs 2 --shard 1/2 --json dl.json --no-cache`.
    required: false
    default: ""
  cache:
    description: >-
      Keep the proof cache (~/.cache/dl-verify) between runs with actions/cache ("true" or
      "false").  A cached answer is believed only under the key kept with it, which the
      runner's cache storage holds.
    required: false
    default: "true"

outputs:
  junit:
    description: The path of the JUnit XML report.
    value: ${{ inputs.junit }}

runs:
  using: composite
  steps:
    - name: Set up Python
      uses: actions/setup-python@v5
      with:
        python-version: ${{ inputs.python-version }}

    - name: Restore the proof cache (saved again after the job)
      if: inputs.cache == 'true'
      uses: actions/cache@v4
      with:
        path: ~/.cache/dl-verify
        key: dl-verify-${{ runner.os }}-${{ github.sha }}-${{ github.run_id }}
        restore-keys: |
          dl-verify-${{ runner.os }}-${{ github.sha }}-
          dl-verify-${{ runner.os }}-

    - name: Install dl (from the action's checkout)
      shell: bash
      run: |
        python -m venv "$RUNNER_TEMP/dl-venv"
        "$RUNNER_TEMP/dl-venv/bin/python" -m pip install --quiet --disable-pip-version-check "$GITHUB_ACTION_PATH"

    - name: dl verify
      shell: bash
      # Inputs reach the script through the environment, never pasted into it, so a target
      # name cannot inject shell code.  Targets and args are split on blanks on purpose;
      # `set -f` keeps a `*` in them from being expanded by the shell.
      env:
        DL_TARGETS: ${{ inputs.targets }}
        DL_JUNIT: ${{ inputs.junit }}
        DL_ARGS: ${{ inputs.args }}
      run: |
        set -f
        # shellcheck disable=SC2086
        "$RUNNER_TEMP/dl-venv/bin/dl" verify $DL_TARGETS --junit "$DL_JUNIT" $DL_ARGS
