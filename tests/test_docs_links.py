"""The README stays a front page and every page it leads to is reachable: README.md is at most 300 lines, and
every relative link in README.md, CONTRIBUTING.md and docs/*.md names a file that exists and, with a #anchor,
a heading (or an explicit anchor) of that file, slugged as GitHub slugs headings. The README keeps the exact test
command CI runs (`.ci/run`), one committed picture, and a node diagram that names mission.launch's nodes and the
topics its recorder keeps."""
from __future__ import annotations

import re
import unicodedata
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, List, Set, Tuple

import pytest


ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 300
PICTURE_MAX_BYTES = 150 * 1024
MISSION_LAUNCH = ROOT / "catkin_ws/src/drone_ml_main/launch/mission.launch"
SIM_LAUNCH = ROOT / "catkin_ws/src/uav_sim_bridge/launch/mavros_posix_sitl_CUSTOM.launch"

FENCE = re.compile(r"^\s*(```|~~~)")
INLINE_CODE = re.compile(r"(`+)(.+?)\1", re.DOTALL)
# [text](target "title") and ![alt](target): the text may hold one level of brackets and span lines
INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_DEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.MULTILINE)
HTML_LINK = re.compile(r"<(?:a|img)\b[^>]*?\b(?:href|src)=\"([^\"]+)\"", re.IGNORECASE)
HTML_ANCHOR = re.compile(r"<a\b[^>]*?\b(?:name|id)=\"([^\"]+)\"", re.IGNORECASE)
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def doc_files() -> List[Path]:
    """The pages whose links are checked: README.md, CONTRIBUTING.md and every docs/*.md."""
    return [ROOT / "README.md", ROOT / "CONTRIBUTING.md"] + sorted((ROOT / "docs").glob("*.md"))


def prose(text: str) -> str:
    """``text`` without its fenced code blocks (lines blanked, so line numbers hold): links there are code.

    :param text: a Markdown page.
    """
    out, fenced = [], False
    for line in text.split("\n"):
        if FENCE.match(line):
            fenced = not fenced
            out.append("")
        else:
            out.append("" if fenced else line)
    return "\n".join(out)


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: its rendered text lower-cased, every character that is not a letter,
    mark, number, connector (``_``), space or hyphen dropped, each space a hyphen (github-slugger's rule).

    :param heading: a heading's Markdown text, without the leading #s.
    """
    text = INLINE_CODE.sub(lambda m: m.group(2), heading)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link or image: its text
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML
    out = []
    for char in text.strip().lower():
        if char == " ":
            out.append("-")
        elif char == "-" or unicodedata.category(char)[0] in "LMN" or unicodedata.category(char) == "Pc":
            out.append(char)
    return "".join(out)


def anchors(path: Path) -> Set[str]:
    """Every #anchor ``path`` offers: its headings' slugs (a repeated one gets -1, -2, ... as on GitHub) and its
    explicit ``<a name=...>`` / ``id=...`` anchors.

    :param path: a Markdown page.
    """
    text = prose(path.read_text())
    seen: Dict[str, int] = {}
    found = set(HTML_ANCHOR.findall(text))
    for line in text.split("\n"):
        match = HEADING.match(line)
        if not match:
            continue
        slug = github_slug(match.group(2))
        found.add(slug if slug not in seen else f"{slug}-{seen[slug]}")
        seen[slug] = seen.get(slug, 0) + 1
    return found


def relative_links(path: Path) -> List[str]:
    """The relative targets ``path`` links to (inline links, images, reference definitions, HTML href/src),
    outside code; links with a scheme (https:, mailto:) are not ours to check.

    :param path: a Markdown page.
    """
    text = INLINE_CODE.sub("code", prose(path.read_text()))
    targets = INLINE_LINK.findall(text) + REFERENCE_DEF.findall(text) + HTML_LINK.findall(text)
    return [t for t in targets if not SCHEME.match(t)]


def broken_links(path: Path) -> List[Tuple[str, str]]:
    """(target, why) for each relative link of ``path`` that does not resolve.

    :param path: a Markdown page.
    """
    broken = []
    for target in relative_links(path):
        file_part, _, anchor = target.partition("#")
        linked = path if not file_part else (path.parent / file_part).resolve()
        if not linked.exists():
            broken.append((target, f"no file {linked}"))
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append((target, f"no heading #{anchor} in {linked.name}"))
    return broken


@pytest.mark.parametrize("page", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page: Path) -> None:
    assert page.exists(), page
    assert broken_links(page) == [], f"{page.relative_to(ROOT)}: broken links"


def test_the_checker_finds_a_missing_file_and_a_missing_heading(tmp_path: Path) -> None:
    (tmp_path / "other.md").write_text("# Coming from PX4 SITL + Gazebo\n\n## Where a mission's time goes\n\n## A\n"
                                       "\n## A\n\n```\n# not a heading\n```\n")
    (tmp_path / "page.md").write_text(
        "[ok](other.md#coming-from-px4-sitl--gazebo) [ok](other.md#where-a-missions-time-goes) [ok](other.md#a-1)\n"
        "[gone](missing.md) [bad anchor](other.md#not-a-heading) ![pic](img/none.png) [self](#nowhere)\n"
        "`[in code](not_checked.md)` [web](https://example.com/x.md)\n\n```\n[fenced](not_checked.md)\n```\n")
    found = {target for target, _ in broken_links(tmp_path / "page.md")}
    assert found == {"missing.md", "other.md#not-a-heading", "img/none.png", "#nowhere"}


@pytest.mark.parametrize("heading, slug", [
    ("Coming from PX4 SITL + Gazebo", "coming-from-px4-sitl--gazebo"),
    ("Where a mission's time goes", "where-a-missions-time-goes"),
    ("Launch arguments of `mavros_posix_sitl_CUSTOM.launch`", "launch-arguments-of-mavros_posix_sitl_customlaunch"),
    ("Bad and abusive input: refused, counted, the bridge flies on",
     "bad-and-abusive-input-refused-counted-the-bridge-flies-on"),
    ("What `make demo` leaves in `runs/demo/`", "what-make-demo-leaves-in-runsdemo"),
])
def test_headings_slug_as_on_github(heading: str, slug: str) -> None:
    assert github_slug(heading) == slug


def test_the_readme_is_a_front_page() -> None:
    lines = (ROOT / "README.md").read_text().split("\n")
    count = len(lines) - (lines[-1] == "")
    assert count <= README_MAX_LINES, f"README.md has {count} lines; the rest belongs in docs/"


def test_the_readme_test_command_is_the_one_ci_runs() -> None:
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## The two commands\n\n```bash\n(.*?)```", readme, re.DOTALL)
    assert block, "README.md: no code block under 'The two commands'"
    commands = [line.split("#")[0].strip() for line in block.group(1).splitlines()]
    assert commands == ["make demo", "make test"], commands
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert "make test" in ci, ".ci/run must run the README's test command, `make test`"


def test_the_readme_shows_one_small_committed_picture() -> None:
    readme = prose((ROOT / "README.md").read_text())
    pictures = re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", readme)
    assert len(pictures) == 1, pictures
    picture = ROOT / pictures[0]
    assert picture.is_file() and picture.stat().st_size <= PICTURE_MAX_BYTES, picture
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{picture} is not a PNG"


def _mission_nodes_and_recorded_topics() -> Tuple[Set[str], Set[str]]:
    """The node names mission.launch starts (the simulator's from the launch file it includes) and the topics its
    recorder keeps by default, in the root namespace."""
    nodes = {n.get("name") for n in ET.parse(MISSION_LAUNCH).getroot().iter("node")}
    nodes |= {n.get("name") for n in ET.parse(SIM_LAUNCH).getroot().iter("node") if n.get("type") == "sim_node.py"}
    recorder = next(n for n in ET.parse(MISSION_LAUNCH).getroot().iter("node") if n.get("type") == "record")
    words = recorder.get("args", "").replace("$(arg topic_ns)", "/").split()
    topics = {word for word in words if word.startswith("/")}
    return {n for n in nodes if n}, topics


def test_the_readme_diagram_names_the_missions_nodes_and_recorded_topics() -> None:
    diagram = re.search(r"```mermaid\n(.*?)```", (ROOT / "README.md").read_text(), re.DOTALL)
    assert diagram, "README.md: no mermaid diagram"
    nodes, topics = _mission_nodes_and_recorded_topics()
    assert {"uav_sim_bridge", "actuate_RL_choice", "iris_follow_targets"} <= nodes, nodes
    missing = sorted(n for n in nodes if n not in diagram.group(1))
    assert not missing, f"mission.launch nodes missing from the README's diagram: {missing}"
    assert len(topics) >= 9, topics  # pose, setpoints, state, ground truth, model states, debug, status, action, ...
    spelled = set(re.findall(r"/[A-Za-z_][\w/]*", diagram.group(1)))
    missing_topics = sorted(topics - spelled)
    assert not missing_topics, f"recorded topics missing from the README's diagram: {missing_topics}"
