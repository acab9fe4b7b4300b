"""Where the checkout's files are, for the tests (the library itself never looks at the checkout)."""

from pathlib import Path

#: The repository root: the folder holding config.yaml, Snakefile and src/.
REPO_ROOT = Path(__file__).resolve().parents[1]
#: The workflow's config.yaml.
DEFAULT_CONFIG = REPO_ROOT / "config.yaml"
#: The package's source folder.
PKG = REPO_ROOT / "src" / "cmoffset"
