"""Packaging details pyproject.toml cannot say: the paper's models and proofs stay at the top
of the repository (models/, proofs/) and ship inside the package as dl/_bundled/models and
dl/_bundled/proofs, where dl.pipeline.locate finds them after a regular (wheel) install."""
from setuptools import find_packages, setup

BUNDLED = {
    "dl._bundled.models": "models",
    "dl._bundled.models.open": "models/open",
    "dl._bundled.proofs": "proofs",
}

setup(
    packages=find_packages(include=["dl", "dl.*"]) + list(BUNDLED),
    package_dir=BUNDLED,
    package_data={
        "dl._bundled.models": ["*.kyx"],
        "dl._bundled.models.open": ["*.kyx", "*.md"],
        "dl.report": ["schema/*.json"],
    },
)
