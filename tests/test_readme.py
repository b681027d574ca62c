"""The README's code runs as written: every ```python block, and every ```sh block except those
that install the package or run this suite, from the root of the clone, as a new user pastes
them. The main command must be among them and must write Spot's picture."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import imageio.v3 as iio
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")
# Running these from a test would reinstall the package into the environment under test, or
# run this suite inside itself.
SKIPPED = re.compile(r"\bpip install\b|\bpytest\b")
MAIN_COMMAND = "renderer render scenes/spot/spot.obj"
TIMEOUT = 600  # seconds: a cold Numba cache compiles the kernels first
CONVENTIONS = os.path.join(ROOT, "docs", "conventions.md")


def readme_blocks(language: str) -> list[str]:
    """The bodies of the README's fenced code blocks in `language`, in order."""
    with open(README, encoding="utf-8") as fh:
        text = fh.read()
    return re.findall(rf"^```{language}[ \t]*\n(.*?)^```[ \t]*$", text, re.M | re.S)


PYTHON_BLOCKS = readme_blocks("python")
SH_BLOCKS = [b for b in readme_blocks("sh") if not SKIPPED.search(b)]


def commands(block: str) -> list[str]:
    """The commands of a shell block: comments and blank lines dropped, continued lines joined."""
    joined = re.sub(r"\\\n", " ", block)
    return [line.strip() for line in joined.splitlines()
            if line.strip() and not line.strip().startswith("#")]


@pytest.fixture
def clone_root(tmp_path):
    """A folder that stands in for the clone's root: a link to each of its top-level entries, so
    that the README's relative paths resolve as written, while what it writes (out.png,
    spot.png) lands here instead of in the clone. The package itself is left out, so that
    `import renderer` finds the installed package, as it does from the real root."""
    root = tmp_path / "root"
    root.mkdir()
    for name in os.listdir(ROOT):
        if name.startswith(".") or name == "renderer" or name.endswith(".egg-info"):
            continue
        os.symlink(os.path.join(ROOT, name), root / name)
    return root


def _env() -> dict:
    """The environment of a user whose shell finds the `renderer` script beside this Python."""
    env = dict(os.environ)
    env.pop("RENDERER_DEBUG", None)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    return env


def test_the_readme_has_a_library_example_and_the_main_command():
    assert PYTHON_BLOCKS, "README.md has no ```python block"
    assert any(c.startswith(MAIN_COMMAND) for b in SH_BLOCKS for c in commands(b)), \
        f"README.md runs no `{MAIN_COMMAND} ...` outside the skipped blocks"


def test_skipped_blocks_only_set_up_and_test():
    """The skip pattern must not hide a command that a user is meant to run."""
    for block in readme_blocks("sh"):
        if SKIPPED.search(block):
            for command in commands(block):
                assert not re.match(r"(renderer|python -m renderer)\b", command), command


@pytest.mark.parametrize("index", range(len(PYTHON_BLOCKS)))
def test_python_block_runs(index, clone_root, tmp_path):
    script = tmp_path / f"readme_block_{index}.py"  # outside clone_root: not on its sys.path
    script.write_text(PYTHON_BLOCKS[index], encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], cwd=clone_root, env=_env(),
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"README python block {index} failed:\n{PYTHON_BLOCKS[index]}\n{proc.stderr}"


@pytest.mark.parametrize("index", range(len(SH_BLOCKS)))
def test_sh_block_runs(index, clone_root):
    block = SH_BLOCKS[index]
    if shutil.which("bash") is None:
        pytest.skip("no bash to run the README's shell blocks")
    proc = subprocess.run(["bash", "-e", "-c", block], cwd=clone_root, env=_env(),
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"README sh block {index} failed:\n{block}\n{proc.stderr}"
    for command in commands(block):
        if command.startswith(MAIN_COMMAND):
            out = command.split(" -o ", 1)[1].split()[0]
            img = iio.imread(clone_root / out)
            assert img.shape == (700, 700, 3)
            covered = img.max(axis=2) > 0
            assert 0.05 < covered.mean() < 0.6  # Spot framed: neither cut off nor a speck


def _anchor(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_references_to_the_conventions_name_existing_sections():
    """Code, tests and documents cite sections of docs/conventions.md by their anchors: a renamed
    heading must not leave them pointing nowhere."""
    with open(CONVENTIONS, encoding="utf-8") as fh:
        text = fh.read()
    anchors = {_anchor(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}
    cited = [(CONVENTIONS, a) for a in re.findall(r"\]\(#([\w-]+)\)", text)]
    for folder, _, files in os.walk(ROOT):
        parts = os.path.relpath(folder, ROOT).split(os.sep)
        if any(p != "." and (p.startswith(".") or p.endswith(".egg-info")) for p in parts):
            continue
        for name in files:
            if name.endswith((".py", ".md", ".txt")):
                path = os.path.join(folder, name)
                with open(path, encoding="utf-8", errors="replace") as fh:
                    cited += [(path, a) for a in re.findall(r"conventions\.md#([\w-]+)", fh.read())]
    assert len(cited) > 10
    missing = [(os.path.relpath(p, ROOT), a) for p, a in cited if a not in anchors]
    assert not missing, missing
