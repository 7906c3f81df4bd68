"""``beat2g1 leaderboard check``: every problem of every result file of a folder, before it goes on the page.

What the leaderboard can tell from the files alone (:func:`check_results`), each problem a :class:`Problem` of one
of :data:`KINDS`:

* **schema**: the file reads (size, UTF-8, JSON without NaN) and every field passes the result schema (all of its
  problems, not only the first), intervals low <= high;
* **attachment**: the per-clip Parquet is inside the folder, present and matches ``per_clip.sha256``, with as many
  clips and frames as ``coverage`` says; every preview and poster is inside the folder and is what its suffix says;
* **group**: what the comparability group rests on agrees with itself: the FGD was computed with the encoder the
  result names, every metric is of the result's benchmark version, the coverage adds up;
* **clash**: no two files claim one entry id (the site would skip the later one);
* **hostile**: no string the page shows carries markup, control or bidirectional-override characters, a
  spreadsheet formula or a non-http(s) link: the site escapes, neutralises or unlinks them (:mod:`leaderboard.render`,
  :mod:`leaderboard.downloads`), so on the page they would read as garbage, not as the contributor meant.

What only the benchmark knows (aggregates recomputed from the per-clip file, the release's official encoder and
dataset hashes, self-reported figures marked as such) comes from a :data:`Verifier` the command line passes in,
since the leaderboard imports nothing of the benchmark.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import pyarrow.parquet as pq

from leaderboard.downloads import FORMULA_START
from leaderboard.load import _metrics, _Reject, attachments, read_document, result_files
from leaderboard.model import GroupKey, Result
from leaderboard.render import http_url
from leaderboard.schema import validate

#: Every kind of problem this module finds, with what it checks.
KINDS = {
    "schema": "the file reads and passes the result schema",
    "attachment": "the per-clip file and previews are present, inside the folder and what they claim",
    "group": "the comparability group's fields agree with each other",
    "clash": "one file per entry id",
    "hostile": "no markup, control characters, formulas or non-http(s) links in shown strings",
}
#: Markup the page would show escaped: a tag, a comment or a character reference.
_MARKUP = re.compile(r"<[A-Za-z/!?]|&(#\d+|#x[0-9A-Fa-f]+|[A-Za-z]+);")
#: Bidirectional overrides and isolates: they reorder the text around them.
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


@dataclass(frozen=True)
class Problem:
    """One problem of one result file: the file (relative to the results folder), its kind, the dotted field of the
    JSON it concerns (``$``: the whole file) and what is wrong with the fix."""

    file: str
    kind: str
    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.kind}: field {self.field}: {self.message}"


class FieldProblem(Protocol):
    """What a verifier reports about one file (its kind, field and message; the file is added here)."""

    kind: str
    field: str
    message: str


#: ``verify(record, per_clip)``: the problems of a schema-valid result ``record`` whose per-clip file is ``per_clip``
#: (None when it is missing or refused, reported here).
Verifier = Callable[[dict[str, Any], Path | None], Iterable[FieldProblem]]


@dataclass
class CheckReport:
    """What :func:`check_results` found: the files checked, every problem, and each valid file's group."""

    files: list[str] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    groups: dict[str, GroupKey] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when no file has a problem."""
        return not self.problems

    def kinds(self) -> list[str]:
        """The kinds of problem found, each once, in the order found."""
        return list(dict.fromkeys(p.kind for p in self.problems))


def _strings(node: Any, path: str = "$") -> Iterator[tuple[str, str]]:
    """Every ``(dotted field, string)`` of a JSON document, object keys included."""
    if isinstance(node, str):
        yield path, node
    elif isinstance(node, dict):
        for key, value in node.items():
            child = str(key) if path == "$" else f"{path}.{key}"
            yield child, str(key)
            yield from _strings(value, child)
    elif isinstance(node, list):
        for k, value in enumerate(node):
            yield from _strings(value, f"{path}.{k}" if path != "$" else str(k))


def hostile_strings(document: Any) -> list[tuple[str, str]]:
    """``(field, message)`` for each string of ``document`` the page would not show as written (module docstring)."""
    found = []
    for where, text in _strings(document):
        reasons = []
        if _MARKUP.search(text):
            reasons.append("markup (shown escaped, as text)")
        if any(unicodedata.category(c) == "Cc" and c not in "\t\n" for c in text) or _BIDI & set(text):
            reasons.append("control or bidirectional-override characters")
        if text.startswith(FORMULA_START) and where.startswith("entry."):
            reasons.append("a spreadsheet formula (results.csv prefixes it with an apostrophe)")
        if reasons:
            found.append((where, f"{' and '.join(reasons)} in {text[:60]!r}; write plain text"))
    url = document.get("entry", {}).get("url") if isinstance(document, dict) else None
    if isinstance(url, str) and http_url(url) is None:
        found.append(("entry.url", f"{url[:60]!r} is not an http(s) URL of at most 2000 characters: shown as text, "
                                   "never linked; give the paper's or code's https:// address"))
    return found


def _group_problems(raw: dict[str, Any]) -> list[tuple[str, str]]:
    """``(field, message)`` where the fields the comparability group rests on disagree (module docstring)."""
    found = []
    encoder = raw["encoder"]["sha256"]
    fgd = raw["metrics"].get("fgd", {}).get("parameters", {}).get("encoder_sha256")
    if fgd is not None and fgd != encoder:
        found.append(("metrics.fgd.parameters.encoder_sha256", f"FGD was computed with encoder {str(fgd)[:12]}, but "
                                                               f"the result names {encoder[:12]} (encoder.sha256)"))
    for key, metric in raw["metrics"].items():
        if metric["version"] != raw["benchmark_version"]:
            found.append((f"metrics.{key}.version", f"is {metric['version']}, the result's benchmark_version is "
                                                    f"{raw['benchmark_version']}: one result is one version"))
    coverage, dataset = raw["coverage"], raw["dataset"]
    if coverage["clips_in_split"] != dataset["clips_in_split"]:
        found.append(("coverage.clips_in_split", f"is {coverage['clips_in_split']}, dataset.clips_in_split is "
                                                 f"{dataset['clips_in_split']}"))
    complete = coverage["clips_scored"] == coverage["clips_in_split"]
    if coverage["complete"] != complete:
        found.append(("coverage.complete", f"is {coverage['complete']}, but {coverage['clips_scored']} of "
                                           f"{coverage['clips_in_split']} clips were scored"))
    return found


def _per_clip_counts(per_clip: Path, raw: dict[str, Any]) -> list[tuple[str, str]]:
    """The per-clip file's clips and frames against ``coverage``."""
    try:
        table = pq.read_table(per_clip, columns=["clip_id", "frames"])
    except (OSError, ValueError, KeyError) as error:  # pyarrow's errors derive from these
        return [("per_clip.file", f"cannot be read as the per-clip Parquet ({error}); write it with `beat2g1 score`")]
    coverage = raw["coverage"]
    frames = sum(table.column("frames").to_pylist())
    found = []
    if table.num_rows != coverage["clips_scored"]:
        found.append(("coverage.clips_scored", f"is {coverage['clips_scored']}, the per-clip file has "
                                               f"{table.num_rows} clips"))
    if frames != coverage["frames_scored"]:
        found.append(("coverage.frames_scored", f"is {coverage['frames_scored']}, the per-clip file's frames add up "
                                                f"to {frames}"))
    if len(set(table.column("clip_id").to_pylist())) != table.num_rows:
        found.append(("per_clip.file", "lists a clip more than once"))
    return found


def check_results(results_dir: str | Path, verify: Verifier | None = None) -> CheckReport:
    """Check every result file under ``results_dir`` (module docstring) and, with ``verify``, what the benchmark
    checks of each schema-valid one.

    Raises:
        FileNotFoundError: ``results_dir`` is not a folder.
    """
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"results folder {results_dir} does not exist")
    report, owners = CheckReport(), {}
    for path in result_files(results_dir):
        name = path.relative_to(results_dir).as_posix()
        report.files.append(name)

        def add(kind: str, problems: Iterable[tuple[str, str]], name: str = name) -> None:
            report.problems.extend(Problem(name, kind, where, message) for where, message in problems)

        try:
            raw = read_document(path)
        except _Reject as error:
            add("schema", [("$", str(error))])
            continue
        add("hostile", hostile_strings(raw))
        schema = [(p.field, p.message) for p in validate(raw)]
        if not schema:
            try:
                metrics = _metrics(raw)
            except _Reject as error:
                schema = [("metrics", str(error))]
        add("schema", schema)
        if schema:
            continue
        owners.setdefault(raw["entry"]["id"], []).append(name)
        attached = attachments(path, raw)
        add("attachment", attached.problems)
        if attached.per_clip is not None:
            add("attachment", _per_clip_counts(attached.per_clip, raw))
        add("group", _group_problems(raw))
        if verify is not None:
            report.problems.extend(Problem(name, p.kind, p.field, p.message)
                                   for p in verify(raw, attached.per_clip))
        report.groups[name] = Result(path, raw, metrics, attached.previews, attached.per_clip).group_key
    for entry_id, files in owners.items():
        for later in files[1:]:
            report.problems.append(Problem(later, "clash", "entry.id", f"{entry_id!r} is also the id of {files[0]} "
                                           "(the site shows the first file in path order); pick another id "
                                           "(`beat2g1 score --id`)"))
    return report
