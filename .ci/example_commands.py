"""The dct-cosim commands docs/ci.md tells users to run, in order, one per line: the page's
`dct-cosim baseline` line, then the commands of its GitHub Actions workflow, which its GitLab CI
job must run too (exit 1 naming the difference if it does not). Used by tests/test_suites.py and
.ci/wheel, so that the page's examples are what is tested."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml

PAGE = Path(__file__).resolve().parents[1] / "docs" / "ci.md"


def blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.MULTILINE | re.DOTALL)


def dct_cosim_lines(lines: list[str]) -> list[str]:
    return [line.strip() for line in lines if line.strip().startswith("dct-cosim ")]


def example_commands(page: Path = PAGE) -> list[str]:
    text = page.read_text()
    baseline = [line for block in blocks(text, "sh") for line in dct_cosim_lines(block.splitlines())
                if line.startswith("dct-cosim baseline ")]
    configurations = [yaml.safe_load(block) for block in blocks(text, "yaml")]
    github = [c for c in configurations if "jobs" in c]
    gitlab = [c for c in configurations if "jobs" not in c]
    if len(baseline) != 1 or len(github) != 1 or len(gitlab) != 1:
        raise SystemExit(f"{page}: expected one dct-cosim baseline line, one GitHub workflow and one GitLab job, "
                         f"found {len(baseline)}, {len(github)}, {len(gitlab)}")
    github_lines = dct_cosim_lines([line for job in github[0]["jobs"].values() for step in job["steps"]
                                    for line in str(step.get("run", "")).splitlines()])
    gitlab_lines = dct_cosim_lines([line for job in gitlab[0].values() for line in job["script"]])
    if github_lines != gitlab_lines or not github_lines:
        raise SystemExit(f"{page}: the GitHub workflow runs {github_lines}, the GitLab job {gitlab_lines}")
    return baseline + github_lines


if __name__ == "__main__":
    print("\n".join(example_commands(Path(sys.argv[1]) if len(sys.argv) > 1 else PAGE)))
