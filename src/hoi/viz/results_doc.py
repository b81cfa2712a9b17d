"""The generated results page, ``docs/results.md``: a finished run's tables with the commit, date and machine.

``python -m hoi.viz.results_doc --results results --out docs/results.md [--config config/config.yaml ...]``
(``make results-doc``) reads ``<results>/metrics/summary.md``, the tables the workflow's ``summary`` rule wrote,
adds the human-in-the-loop annotation's ``<results>/loop/summary.md`` where the run has one that the summary does
not already hold, and writes them verbatim under a header. With ``--evidence results-seeds/evidence.md`` (``make
seeds``' table over world seeds, :mod:`hoi.metrics.evidence`) that table comes first, as the page's headline, and
``--probe results-probe`` adds the unseen-interaction probe's section of that run's summary (``make probe``); the
run's own tables follow, their headings one level down. The header says that the page is generated (not to be
edited by hand), the commit of the checkout (``git rev-parse --short HEAD``, ``+dirty`` with uncommitted changes
to tracked files), the date (UTC), the machine (CPU model, cores, memory, Python and torch versions), the config
files named and the code versions the run's jobs recorded (``<results>/tracking/records/``). The README quotes no
result; it links to this page.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import os
import platform
import subprocess
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

#: The tables of a finished run, relative to its results root.
SUMMARY = Path("metrics/summary.md")
#: The human-in-the-loop annotation's table (``snakemake loop``), relative to the results root.
LOOP_SUMMARY = Path("loop/summary.md")
#: Other tables a results root may hold (ablation targets), listed on the page by name, not copied.
OTHER_TABLES = ("metrics/ablation_*.md", "metrics/validation_fits.md", "metrics/behave.md")
#: The unseen-interaction probe's section of a probe run's summary (hoi.metrics.summary.unseen), by its heading.
PROBE_HEADING = "## Unseen interactions"
#: How many of the jobs' recorded code versions the page names (the most frequent first).
MAX_VERSIONS = 6
_UTC = dt.timezone(dt.timedelta(0))  # datetime.UTC is Python 3.11's; pyproject.toml allows 3.10


@dataclass(frozen=True)
class Machine:
    """Where the page was generated: the CPU model, its logical cores, memory, Python and torch versions."""

    cpu: str
    cores: int
    ram_gib: float
    python: str
    torch: str

    def line(self) -> str:
        """One Markdown line: ``<cpu>, <n> cores, <ram> GiB RAM; Python <v>, torch <v>``."""
        return f"{self.cpu}, {self.cores} cores, {self.ram_gib:.1f} GiB RAM; Python {self.python}, torch {self.torch}"


def _cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "cpu model") and value.strip():
                return " ".join(value.split())
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def _ram_gib(meminfo: Path = Path("/proc/meminfo")) -> float:
    try:
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) / 2**20  # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        return float("nan")


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))  # the cores this process may use (a container's, a cgroup's)
    except AttributeError:
        return os.cpu_count() or 1


def _torch_version() -> str:
    try:
        return metadata.version("torch")  # without importing torch (2-3 s)
    except metadata.PackageNotFoundError:
        return "not installed"


def machine_info() -> Machine:
    """This machine, read from ``/proc/cpuinfo``, ``/proc/meminfo`` and the installed packages."""
    return Machine(_cpu_model(), _cores(), _ram_gib(), platform.python_version(), _torch_version())


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10, check=True
    ).stdout.strip()


def checkout_commit(repo: str | os.PathLike = ".") -> str:
    """``git rev-parse --short HEAD`` of ``repo``, with ``+dirty`` when a tracked file has uncommitted changes;
    ``unknown (not a git checkout)`` outside one."""
    try:
        sha = _git(Path(repo), "rev-parse", "--short", "HEAD")
        dirty = _git(Path(repo), "status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return sha + ("+dirty" if dirty else "")


def recorded_code_versions(results: str | os.PathLike) -> Counter[str]:
    """How many of the run's job records (``tracking/records/**/*.json``) carry each ``code_version`` tag."""
    counts: Counter[str] = Counter()
    for path in sorted(Path(results, "tracking", "records").glob("**/*.json")):
        try:
            version = json.loads(path.read_text()).get("tags", {}).get("code_version")
        except (OSError, ValueError, AttributeError):
            continue
        if version:
            counts[str(version)] += 1
    return counts


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def _mtime_utc(path: Path) -> str:
    return dt.datetime.fromtimestamp(path.stat().st_mtime, _UTC).strftime("%Y-%m-%d %H:%M UTC")


def _first_line(text: str) -> str:
    return next((line.strip() for line in text.splitlines() if line.strip()), "")


def probe_section(summary: str) -> str | None:
    """The unseen-interaction probe's section of a run's ``summary.md`` (from its heading to the next ``## ``
    heading), or None where the summary has none."""
    lines = summary.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(PROBE_HEADING)), None)
    if start is None:
        return None
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(lines[start:end]).rstrip() + "\n"


def _demote(markdown: str) -> str:
    """Headings one level down (``#`` -> ``##``), so that a document's title sits under the page's sections."""
    return "\n".join("#" + line if line.startswith("#") else line for line in markdown.splitlines()) + "\n"


def results_document(
    results: str | os.PathLike,
    configs: Sequence[str | os.PathLike] = (),
    repo: str | os.PathLike = ".",
    machine: Machine | None = None,
    now: dt.datetime | None = None,
    evidence: str | os.PathLike | None = None,
    probe: str | os.PathLike | None = None,
) -> str:
    """The page's Markdown for the finished run under ``results``.

    Args:
        results: the run's results root, as the page should name it (e.g. ``results``).
        configs: the config files of the run, named on the page with a short SHA-256 of their content.
        repo: the checkout whose commit the page names.
        machine: defaults to :func:`machine_info`.
        now: the page's date; defaults to the current UTC time.
        evidence: ``make seeds``' ``evidence.md``, put first as the headline (its headings one level down).
        probe: a probe run's results root (``make probe``): its summary's unseen-interaction section is added.

    Raises:
        FileNotFoundError: ``<results>/metrics/summary.md`` is missing (the message names it and how to make it), or
            ``evidence`` or ``<probe>/metrics/summary.md`` is (or the probe's summary has no probe section).
    """
    root = Path(results)
    summary_path = root / SUMMARY
    if not summary_path.is_file():
        raise FileNotFoundError(
            f"{summary_path}: no such file; finish a run first (make demo, or snakemake --cores 2 with this "
            "results root), then make results-doc"
        )
    summary = summary_path.read_text(encoding="utf-8")
    sections, sources = [], []
    if evidence is not None:
        ev_path = Path(evidence)
        if not ev_path.is_file():
            raise FileNotFoundError(f"{ev_path}: no such file; run make seeds (or make seeds-evidence) first")
        sections.append(_demote(ev_path.read_text(encoding="utf-8").rstrip()))
        sources.append(f"`{ev_path}` (written {_mtime_utc(ev_path)})")
    if probe is not None:
        probe_path = Path(probe) / SUMMARY
        if not probe_path.is_file():
            raise FileNotFoundError(f"{probe_path}: no such file; run make probe first")
        section = probe_section(probe_path.read_text(encoding="utf-8"))
        if section is None:
            raise FileNotFoundError(f"{probe_path}: no '{PROBE_HEADING}' section; is it a make probe run's summary?")
        sections.append(f"{section.rstrip()}\n\nFrom the probe run under `{probe}` (`make probe`: its own config).\n")
        sources.append(f"`{probe_path}` (written {_mtime_utc(probe_path)})")
    nested = bool(sections)  # the run's tables sit under a heading of their own, after the evidence
    if nested:
        sections.append(f"# One run's tables: `{root}`\n\n" + _demote(summary.rstrip()))
    else:
        sections.append(summary.rstrip() + "\n")
    sources.append(f"`{summary_path}` (written {_mtime_utc(summary_path)})")
    loop_path = root / LOOP_SUMMARY
    if loop_path.is_file():
        loop = loop_path.read_text(encoding="utf-8")
        if loop.strip() and _first_line(loop) not in summary:
            sections.append(_demote(loop.rstrip()) if nested else loop.rstrip() + "\n")
            sources.append(f"`{loop_path}` (written {_mtime_utc(loop_path)})")
    machine = machine or machine_info()
    now = now or dt.datetime.now(_UTC)
    config_items = []
    for c in configs:
        p = Path(c)
        config_items.append(f"`{c}` (sha256 {_sha256(p)})" if p.is_file() else f"`{c}` (not found)")
    versions = recorded_code_versions(root)
    others = sorted({p for pattern in OTHER_TABLES for p in root.glob(pattern)} - {summary_path})
    header = [
        "<!-- Generated by `make results-doc` (python -m hoi.viz.results_doc): do not edit by hand. -->",
        "",
        f"This page is generated by `make results-doc` from the finished run under `{root}`; do not edit it by hand"
        " (rerun the target after a run). The tables below are copied verbatim from the files listed under "
        "**Tables from** (a file's headings one level down where the page nests it).",
        "",
        f"- **Commit:** `{checkout_commit(repo)}` (the checkout when this page was generated)",
        f"- **Date:** {now.astimezone(_UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- **Machine:** {machine.line()}",
        f"- **Config files:** {', '.join(config_items) if config_items else 'none named'}",
        f"- **Tables from:** {', '.join(sources)}",
    ]
    if versions:
        ranked = versions.most_common()
        listed = ", ".join(f"`{v}` ({n} job{'s' if n != 1 else ''})" for v, n in ranked[:MAX_VERSIONS])
        if len(ranked) > MAX_VERSIONS:
            rest = ranked[MAX_VERSIONS:]
            listed += f" and {len(rest)} more ({sum(n for _, n in rest)} jobs)"
        header.append(
            f"- **Code versions the run's jobs recorded** (a job reruns only when its inputs or settings change, so "
            f"a results root may hold several): {listed}"
        )
    if others:
        listed = ", ".join(f"`{p}`" for p in others)
        header.append(f"- **Other tables in this results root (not copied here):** {listed}")
    return "\n".join(header) + "\n\n" + "\n".join(sections)


def write_results_doc(
    results: str | os.PathLike,
    out: str | os.PathLike = "docs/results.md",
    configs: Sequence[str | os.PathLike] = (),
    repo: str | os.PathLike = ".",
    evidence: str | os.PathLike | None = None,
    probe: str | os.PathLike | None = None,
) -> Path:
    """Write :func:`results_document` to ``out`` (its folder created if missing); returns ``out``."""
    text = results_document(results, configs, repo, evidence=evidence, probe=probe)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (2 when the summary is missing)."""
    ap = argparse.ArgumentParser(prog="python -m hoi.viz.results_doc", description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", default="results", help="the finished run's results root (default: results)")
    ap.add_argument("--out", default="docs/results.md", help="the page to write (default: docs/results.md)")
    ap.add_argument(
        "--config", action="append", default=[], help="a config file of the run (repeat for several, in order)"
    )
    ap.add_argument("--repo", default=".", help="the checkout whose commit the page names (default: .)")
    ap.add_argument("--evidence", help="make seeds' evidence.md, put first as the page's headline")
    ap.add_argument("--probe", help="a make probe run's results root: its unseen-interaction table is added")
    args = ap.parse_args(argv)
    try:
        out = write_results_doc(args.results, args.out, args.config, args.repo, args.evidence, args.probe)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
