"""``scripts/results.sh`` (``make results``) regenerates every evaluation output the docs link."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "results.sh"


def _produced() -> set[str]:
    """File names the script writes into OUT."""
    text = SCRIPT.read_text()
    names = set()
    for name in re.findall(r"^ablation (\w+) ", text, flags=re.M):
        names |= {f"{name}.json", f"{name}_trials.json", f"{name}.png"}
    loops = dict(re.findall(r"for (\w+) in ([\w ]+); do", text))
    for name in re.findall(r"\$OUT/([\w$]+\.(?:png|json))", text):
        variable = re.search(r"\$(\w+)", name)
        if variable is None:
            names.add(name)
        elif variable.group(1) in loops:  # ($name is the ablation function's, above)
            names |= {name.replace(variable.group(0), value)
                      for value in loops[variable.group(1)].split()}
    return names


def _linked() -> set[str]:
    """Result files in docs/ that the README and the docs link or name."""
    names = set()
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = doc.read_text()
        names |= set(re.findall(r"\]\((\w+\.(?:png|json))\)", text))
        names |= set(re.findall(r"docs/(\w+\.(?:png|json))", text))
    return names


def test_every_result_the_docs_link_is_regenerated_by_the_script():
    linked = _linked()
    assert {"ablation.json", "tracking.png", "control_clearance.png"} <= linked
    assert linked <= _produced(), sorted(linked - _produced())
    for name in linked:
        assert (ROOT / "docs" / name).is_file(), name


def test_quick_mode_refuses_to_overwrite_docs():
    result = subprocess.run(["bash", str(SCRIPT)], cwd=ROOT, capture_output=True, text=True,
                            env={"QUICK": "1", "OUT": "docs", "PATH": "/usr/bin:/bin"})
    assert result.returncode == 2
    assert "give another OUT than docs" in result.stderr
