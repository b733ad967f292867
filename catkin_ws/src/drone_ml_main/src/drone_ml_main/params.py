"""Thesis parameters (config/Iris_param.yaml), with ROS parameter overrides and unit conversions.

The yaml is the catalogue: a name it does not hold is unknown (KeyError), even when a ROS master is up, so a
typo never silently reads some unrelated parameter. When rospy is initialised a parameter on the server wins:
first the node's private ``~name``, then the mission's ``mission/name`` (:data:`MISSION_NS`, where the launch files
load the catalogue; relative, so inside ``<group ns="uav1">`` it is /uav1/mission/name), then, for one release, the
old place ``name`` beside the node (deprecated: a warning once per name says the new one); otherwise the yaml value.
The mission-wide values outside the catalogue (thesis_mode, switches, protocol.SCENARIO_SEED_PARAM) are read in the
same order by :func:`mission_param`.

Values keep the thesis units (deg, deg/s); convert them with :func:`get_rad` / :func:`deg_to_rad` rather than
inline ``math.radians`` calls so the unit of every angle parameter is decided here once.
"""
from __future__ import annotations

import copy
import difflib
import functools
import math
import os
from pathlib import Path
from typing import Any, Dict, Optional, Sequence, Set, Tuple, Union

import yaml

from drone_ml_main.protocol import MISSION_NS


PathLike = Union[str, os.PathLike]

PACKAGE_NAME = "drone_ml_main"


def _find_package_dir() -> Path:
    """The package folder (config/, segmentation_model/ and the data sets live under it).

    Running from the source tree (devel space, pytest, tools) it is the tree this module sits in, so code and data
    always come from the same checkout; installed (``<prefix>/lib/python3/dist-packages/drone_ml_main``) there is
    no package.xml three levels up and ROS's share folder of the package (``<prefix>/share/drone_ml_main``) is it.

    :raises RuntimeError: installed, and rospkg does not find the package (its setup.bash is not sourced).
    """
    source = Path(__file__).resolve().parent.parent.parent
    if (source / "package.xml").is_file():
        return source
    try:
        import rospkg
    except ImportError as exc:
        raise RuntimeError(f"{PACKAGE_NAME}: not in a source tree and rospkg is missing: {exc}") from exc
    try:
        return Path(rospkg.RosPack().get_path(PACKAGE_NAME))
    except rospkg.ResourceNotFound as exc:
        raise RuntimeError(f"{PACKAGE_NAME}: not in a source tree and not on ROS_PACKAGE_PATH: source the "
                           f"setup.bash of the workspace or install space that holds it") from exc


# The one home of the package folder: every module finds its data under it.
PACKAGE_DIR: Path = _find_package_dir()
DEFAULT_PARAM_PATH: Path = PACKAGE_DIR / "config" / "Iris_param.yaml"

# Parameters the thesis gives in degrees (angles) or degrees per second (rates).
DEG_PARAMS = frozenset({"yaw_lim", "start_yaw", "max_roll", "max_pitch"})
DEG_PER_S_PARAMS = frozenset({"angvel_const", "angvel_const_s", "yaw_rate_search"})

# Thesis spellings that differ from the yaml keys (typos in the thesis tables), accepted by get_param.
ALIASES: Dict[str, str] = {
    "sngvel_const_s": "angvel_const_s",
    "reward_action_out_of_bonds": "reward_action_out_of_bounds",
    "buffer_matrix_lenght": "buffer_matrix_length",
}

_MISSING = object()


class ParamFileError(ValueError):
    """A parameter yaml that cannot be used as the catalogue; the message names the file (and line)."""


class UnknownParamError(KeyError):
    """A parameter name the catalogue does not hold; the message names it and the catalogue's file."""

    def __str__(self) -> str:  # KeyError's own str() would quote the whole sentence
        return str(self.args[0]) if self.args else ""


class Catalogue(dict):
    """The parsed parameter yaml: a plain dict that also remembers the file it came from (``source``)."""

    source: Optional[Path] = None


class _CatalogueLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a key given twice in one mapping (safe_load would keep the last silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> Dict[Any, Any]:
        seen: Dict[Any, int] = {}
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, (str, int, float, bool)) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key '{key}' given twice (first on line {seen[key]})", key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def load_params(path: Optional[PathLike] = None) -> Dict[str, Any]:
    """Parse a parameter yaml (default: the package's config/Iris_param.yaml) into a new dict.

    Raises FileNotFoundError for a missing file and ParamFileError (a ValueError) naming the file and line for
    a yaml syntax error, a key given twice, text that is not UTF-8, or a file that is not a yaml mapping.
    """
    return _read_yaml(Path(path) if path is not None else DEFAULT_PARAM_PATH)


def _read_yaml(path: Path) -> Dict[str, Any]:
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = yaml.load(f, Loader=_CatalogueLoader)  # a SafeLoader: builds no arbitrary objects
    except yaml.YAMLError as exc:
        raise ParamFileError(f"parameter file {path}{_yaml_where(exc)}: invalid yaml: {_yaml_problem(exc)}") from None
    except UnicodeDecodeError as exc:
        raise ParamFileError(f"parameter file {path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    if not isinstance(data, dict):
        raise ParamFileError(f"parameter file {path} is not a yaml mapping of name: value "
                             f"(got {type(data).__name__})")
    catalogue = Catalogue(data)
    catalogue.source = path
    return catalogue


def _yaml_where(exc: yaml.YAMLError) -> str:
    """' line L column C' of a yaml error (1-based), or '' when yaml gives no position."""
    mark = getattr(exc, "problem_mark", None)
    return "" if mark is None else f" line {mark.line + 1} column {mark.column + 1}"


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """The one-line reason of a yaml error, without the source excerpt yaml adds to str(exc)."""
    parts = [getattr(exc, "context", None), getattr(exc, "problem", None)]
    text = ", ".join(p for p in parts if p)
    return text or str(exc).splitlines()[0]


# --- What a catalogue must hold ----------------------------------------------------------------------------------
# Every key the package reads, with the kind of value it must have. check_catalogue refuses a catalogue that misses
# one or holds a value of the wrong kind, naming the file, the line and the key: tools/mission.py runs it before a
# mission starts, and the package catalogue is checked on its first read, so a node stops at start-up with that one
# line rather than on a KeyError or TypeError inside a callback in flight.
_KIND_NAMES: Dict[str, str] = {
    "number": "camera_x_targ start_yaw x_max x_min y_max y_min z_max z_min reward_target_reached "
              "reward_out_of_bounds reward_upside_down reward_action_out_of_bounds",
    "non_negative": "p_alt d_alt p_tx p_ty_far p_ty_near x_min_lim x_max_lim y_max_lim y_min_lim position_noise_sigma",
    "positive": "frontal_camera_rate frontal_camera_hfov downward_camera_rate downward_camera_hfov linvel_const "
                "angvel_const linvel_const_s angvel_const_s pos_toll vel_toll publishkey_rate buff_toll targ_LOC_toll "
                "cct yaw_lim pos_toll_outer vel_toll_outer h_avg_des actuatecomm_rate cubes_toll pos_toll_RL "
                "yaw_rate_search time_limit max_roll max_pitch service_timeout",
    "count": "unet_buffer_size unet_epochs unet_batch_size buffer_matrix_length n_actions nepisodes nsteps nep_eval "
             "nst_eval memory batch_size",
    "seed": "noise_seed",
    "vec3": "frontal_camera_rpy frontal_camera_xyz downward_camera_rpy downward_camera_xyz start_point",
    "size": "frontal_camera_size downward_camera_size",
    "text": "unet_optimizer unet_loss agent",
    "flag": "unet_from_logits",
    "formula": "reward_all_target_reached",
}
#: yaml key -> kind of value (a key of _KINDS)
SCHEMA: Dict[str, str] = {name: kind for kind, names in _KIND_NAMES.items() for name in names.split()}
#: (low, high): the workspace limits must leave a workspace
ORDERED: Tuple[Tuple[str, str], ...] = (("x_min", "x_max"), ("y_min", "y_max"), ("z_min", "z_max"))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_integer(value: Any) -> bool:  # as get_int reads it: 15 or 15.0
    return _is_number(value) and float(value).is_integer()


_KINDS: Dict[str, Tuple[Any, str]] = {
    "number": (_is_number, "a finite number"),
    "non_negative": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "positive": (lambda v: _is_number(v) and v > 0, "a number > 0"),
    "count": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "seed": (lambda v: _is_integer(v) and v >= 0, "an integer >= 0"),
    "vec3": (lambda v: isinstance(v, list) and len(v) == 3 and all(map(_is_number, v)), "a list of 3 numbers"),
    "size": (lambda v: isinstance(v, list) and len(v) == 2 and all(_is_integer(x) and x >= 1 for x in v),
             "[width, height], integers >= 1"),
    "text": (lambda v: isinstance(v, str) and v.strip() != "", "a non-empty string"),
    "flag": (lambda v: isinstance(v, bool), "true or false"),
    "formula": (lambda v: isinstance(v, dict) and set(v) == {"constant", "time_sq_coeff"}
                and all(map(_is_number, v.values())), "{constant: number, time_sq_coeff: number}"),
}


def check_catalogue(catalogue: Dict[str, Any]) -> None:
    """Refuse a catalogue that misses a key of :data:`SCHEMA`, holds a value of the wrong kind there, or whose
    workspace limits leave no workspace (:data:`ORDERED`): ParamFileError naming the file and every problem, with
    the line of each bad value. Keys beyond SCHEMA are not checked (load_params also reads partial test files)."""
    source = getattr(catalogue, "source", None)
    problems = []
    missing = [key for key in SCHEMA if key not in catalogue]
    if missing:
        problems.append(f"missing {', '.join(repr(k) for k in missing)} (every key of {DEFAULT_PARAM_PATH.name} "
                        f"is required)")
    for key, kind in SCHEMA.items():
        accepts, expected = _KINDS[kind]
        if key in catalogue and not accepts(catalogue[key]):
            problems.append(f"{_line_of(source, key)}'{key}' is {catalogue[key]!r}, expected {expected}")
    for low, high in ORDERED:
        if all(_is_number(catalogue.get(k)) for k in (low, high)) and catalogue[low] >= catalogue[high]:
            problems.append(f"{_line_of(source, low)}'{low}' ({catalogue[low]}) is not below '{high}' "
                            f"({catalogue[high]})")
    if problems:
        where = f"parameter file {source}" if source is not None else "parameter dict"
        raise ParamFileError(f"{where}: " + "; ".join(problems))


def _line_of(source: Optional[Path], key: str) -> str:
    """'line N: ' of a top-level key in the yaml file, or '' when it cannot be told."""
    if source is None:
        return ""
    try:
        lines = Path(source).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return ""
    for number, line in enumerate(lines, 1):
        if line.split(":", 1)[0] == key:
            return f"line {number}: "
    return ""


@functools.lru_cache(maxsize=1)
def _default_catalogue() -> Dict[str, Any]:
    # Read once per process: get_param runs inside callbacks. Callers only ever get deep copies of values.
    catalogue = _read_yaml(DEFAULT_PARAM_PATH)
    check_catalogue(catalogue)
    return catalogue


def canonical_name(name: str) -> str:
    """The yaml key for a parameter name, resolving the thesis's misspellings."""
    return ALIASES.get(name, name)


_UNREACHABLE: Dict[str, int] = {}  # parameter name -> reads answered from the yaml, the server not answering
_DEPRECATED_READS: Set[str] = set()  # names read from their old place (warned once each)


def mission_name(name: str) -> str:
    """``name`` in the mission's namespace, relative (``mission/name``): it resolves in the reading node's namespace,
    so a mission launched in ``<group ns="uav1">`` finds /uav1/mission/name.

    :param name: a parameter name without namespace.
    """
    return f"{MISSION_NS}/{name}"


def _server_value(rospy: Any, name: str) -> Any:
    """~name, then mission/name, then the deprecated old place name (warned once per name), or _MISSING.

    :param rospy: the rospy module (initialised).
    :param name: the parameter name without namespace.
    :raises OSError: the master does not answer (also KeyError, as rospy raises).
    """
    for key in ("~" + name, mission_name(name)):
        if rospy.has_param(key):
            return rospy.get_param(key)
    if not rospy.has_param(name):
        return _MISSING
    if name not in _DEPRECATED_READS:  # once per name: get_param runs inside callbacks
        _DEPRECATED_READS.add(name)
        rospy.logwarn("parameter %s is deprecated, set %s instead (the mission's namespace, drone_ml_main.params; "
                      "the old name is read for this release only)", rospy.resolve_name(name),
                      rospy.resolve_name(mission_name(name)))
    return rospy.get_param(name)


def _rospy_value(name: str) -> Any:
    """Value of ~name, mission/name or (deprecated) name on the parameter server, or _MISSING (also when rospy is
    not initialised or the server does not answer)."""
    try:
        import rospy
    except ImportError:  # pure-python use (unit tests, tools) without ROS installed
        return _MISSING
    if not rospy.core.is_initialized():
        return _MISSING
    try:
        return _server_value(rospy, name)
    except (OSError, KeyError) as exc:  # master gone: the yaml value is still a sane answer
        _UNREACHABLE[name] = _UNREACHABLE.get(name, 0) + 1
        if unreachable_read_count() == 1:  # once per process: a tool reads hundreds of values this way
            rospy.logwarn("parameter %s: parameter server unreachable (%s), using %s; the next such reads are "
                          "counted in drone_ml_main.params.unreachable_reads(), not logged", name, exc,
                          DEFAULT_PARAM_PATH)
    return _MISSING


def mission_param(name: str, default: Any = None) -> Any:
    """A mission-wide value outside the catalogue (thesis_mode, switches, protocol.SCENARIO_SEED_PARAM): ~name, then
    mission/name, then the deprecated old place name, as :func:`get_param` reads; ``default`` when none is set,
    rospy is not initialised or the server does not answer.

    :param name: the parameter name without namespace.
    :param default: the value when the server holds none.
    """
    value = _rospy_value(name)
    return default if value is _MISSING else value


def unreachable_reads() -> Dict[str, int]:
    """Per parameter name, how often this process read the yaml because the parameter server did not answer."""
    return dict(_UNREACHABLE)


def unreachable_read_count() -> int:
    """All of this process's :func:`unreachable_reads`: the summary's ``fallbacks.param_server`` share."""
    return sum(_UNREACHABLE.values())


def get_param(name: str, params: Optional[Dict[str, Any]] = None) -> Any:
    """Value of a thesis parameter: ROS (~name, mission/name, deprecated name) when rospy is initialised, else the
    yaml.

    ``params`` replaces the package yaml as catalogue and fallback (e.g. a dict from :func:`load_params`).
    Raises UnknownParamError (a KeyError) naming the parameter and the catalogue's file when the name is unknown.
    """
    key = canonical_name(name)
    catalogue = params if params is not None else _default_catalogue()
    if key not in catalogue:
        raise UnknownParamError(_unknown_message(name, catalogue))
    value = _rospy_value(key)
    return copy.deepcopy(catalogue[key]) if value is _MISSING else value


def _unknown_message(name: str, catalogue: Dict[str, Any]) -> str:
    """'unknown ... parameter' naming the catalogue's file and the closest names it does hold."""
    source = getattr(catalogue, "source", None)
    where = f"not in {source}" if source is not None else "not in the given parameter dict"
    close = difflib.get_close_matches(name, [k for k in catalogue if isinstance(k, str)], n=3)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown drone_ml_main parameter '{name}' ({where}){hint}"


def get_float(name: str, params: Optional[Dict[str, Any]] = None) -> float:
    """A numeric parameter as float; TypeError if it is not a number."""
    value = get_param(name, params)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"parameter '{name}' is {value!r}, expected a number")
    return float(value)


def get_int(name: str, params: Optional[Dict[str, Any]] = None) -> int:
    """An integer parameter; TypeError for floats with a fraction, strings or bools."""
    value = get_param(name, params)
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"parameter '{name}' is {value!r}, expected an integer")
    return value


def get_str(name: str, params: Optional[Dict[str, Any]] = None) -> str:
    """A string parameter; TypeError otherwise."""
    value = get_param(name, params)
    if not isinstance(value, str):
        raise TypeError(f"parameter '{name}' is {value!r}, expected a string")
    return value


def get_vec3(name: str, params: Optional[Dict[str, Any]] = None) -> Tuple[float, float, float]:
    """A 3-element numeric list parameter (e.g. start_point) as a float tuple; ValueError otherwise."""
    value = get_param(name, params)
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
        raise ValueError(f"parameter '{name}' is {value!r}, expected a list of 3 numbers")
    try:
        return (float(value[0]), float(value[1]), float(value[2]))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"parameter '{name}' is {value!r}, expected a list of 3 numbers") from exc


def deg_to_rad(value_deg: float) -> float:
    """deg -> rad (also deg/s -> rad/s)."""
    return math.radians(value_deg)


def rad_to_deg(value_rad: float) -> float:
    """rad -> deg (also rad/s -> deg/s)."""
    return math.degrees(value_rad)


def get_rad(name: str, params: Optional[Dict[str, Any]] = None) -> float:
    """A parameter the thesis gives in deg or deg/s, converted to rad or rad/s.

    ValueError for a parameter that is not in degrees, so a metre value is never "converted" by mistake.
    """
    key = canonical_name(name)
    if key not in DEG_PARAMS and key not in DEG_PER_S_PARAMS:
        raise ValueError(f"parameter '{name}' is not given in deg or deg/s")
    return deg_to_rad(get_float(key, params))


def all_targets_reward(time_s: float, params: Optional[Dict[str, Any]] = None) -> float:
    """reward_all_target_reached of table 5.4: 250 - 3/100 * time^2 (time in s since the episode start)."""
    spec = get_param("reward_all_target_reached", params)
    try:
        return float(spec["constant"]) + float(spec["time_sq_coeff"]) * time_s * time_s
    except (TypeError, KeyError, ValueError) as exc:
        raise ValueError(f"reward_all_target_reached is {spec!r}, expected {{constant, time_sq_coeff}}") from exc
