"""The ros2_control package around an exported real-time block (``tarek export-controller
--ros2-control``).

:func:`write_package` writes ``<dir>/ros2/<name>_controller/``: ``package.xml``, an ament
``CMakeLists.txt``, the pluginlib description, a ``controller_interface::ControllerInterface``
subclass (``include/<package>/<package>.hpp``, ``src/<package>.cpp``) and a controller
manager YAML, with a copy of the block's ``include/`` and ``src/`` in ``block/`` so that the
package builds on its own in a colcon workspace. The templates are in ``ros2_templates/``;
this module only fills in what the block's :class:`BlockApi` says (its name, joints, sample
period, tunables and the C field names of its structs).

The adapter is written against ros2_control's Jazzy API (``get_optional``/``set_value`` of the
loaned interfaces, ``update`` returning ``return_type::ERROR`` on an error status, which makes
Jazzy's controller manager deactivate the controller) and realtime_tools' (3.x, Jazzy)
``RealtimePublisher`` for its ``~/status`` topic: a ``std_msgs/Float64MultiArray`` of the
status bits, then the sliding surfaces ``s`` and the filter's NIS when the block has them.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from tarek.codegen.compiler import EXACT_FP_FLAGS
from tarek.deploy.header import Block
from tarek.errors import ConfigError

__all__ = ["BlockApi", "Tunable", "block_api", "write_package"]

_TEMPLATES = "tarek.deploy.ros2_templates"


@dataclass(frozen=True)
class Tunable:
    """One field ``double field[len(default)]`` of ``<name>_tunables``, its default the exported
    config's values; it becomes the ROS parameter ``field`` (a double array)."""

    field: str
    default: tuple[float, ...]

    @property
    def size(self) -> int:
        return len(self.default)


@dataclass(frozen=True)
class BlockApi:
    """What the adapter needs to know of the block ``include/<name>.h``."""

    name: str
    joints: tuple[str, ...]
    sample_period: float
    tunables: tuple[Tunable, ...]
    input_q: str = "q_meas"
    input_v: str = "v_meas"
    output_tau: str = "tau"
    #: a C expression of the status bits that stop the controller (the others are reported)
    error_mask: str = ""
    #: the output fields published on ~/status after the status: (field, size), in order
    status_signals: tuple[tuple[str, int], ...] = ()

    @property
    def package(self) -> str:
        return f"{self.name}_controller"

    @property
    def class_name(self) -> str:
        return "".join(part.capitalize() for part in self.package.split("_"))


#: the status bits on which the adapter's update returns ERROR (the others are information)
ERROR_BITS = ("INPUT_NOT_FINITE", "ESTIMATOR_SUSPECT", "STEP_FAILED", "BAD_ARGUMENT")


def block_api(block: Block, joints) -> BlockApi:
    """The adapter's view of an exported block (:func:`tarek.deploy.header.block_of`): every
    tunable a ROS parameter (a double array, its default the config's values)."""
    tunables = tuple(
        Tunable(t.name, tuple(float(x) for x in block.p0[block.parameters.slice(t.name)])) for t in block.tunables
    )
    upper = block.name.upper()
    return BlockApi(
        name=block.name,
        joints=tuple(joints),
        sample_period=float(block.dt),
        tunables=tunables,
        error_mask=" | ".join(f"{upper}_{bit}" for bit in ERROR_BITS),
        status_signals=((("s", block.n),) if block.surface else ()) + ((("nis", 1),) if block.estimator else ()),
    )


def _cpp_double(x: float) -> str:
    return repr(float(x))


def _declare(t: Tunable) -> str:
    values = ", ".join(_cpp_double(x) for x in t.default)
    return f'  auto_declare<std::vector<double>>("{t.field}", std::vector<double>{{{values}}});'


def _read(t: Tunable) -> str:
    return "\n".join(
        [
            "  {",
            f'    const std::vector<double> values = node->get_parameter("{t.field}").as_double_array();',
            f"    if (values.size() != {t.size}u) {{",
            "      RCLCPP_ERROR(",
            f'        node->get_logger(), "parameter {t.field} needs {t.size} values, got %zu", values.size());',
            "      return controller_interface::CallbackReturn::ERROR;",
            "    }",
            f"    for (std::size_t i = 0; i < {t.size}u; ++i) {{",
            f"      tunables_.{t.field}[i] = values[i];",
            "    }",
            "  }",
        ]
    )


def _yaml(t: Tunable) -> str:
    return f"    {t.field}: [{', '.join(repr(float(x)) for x in t.default)}]"


def _status_fill(api: BlockApi) -> str:
    """update's copy of the outputs into ~/status after data[0], the status."""
    lines, at = [], 1
    for field, size in api.status_signals:
        lines.append(f"  for (std::size_t i = 0; i < {size}u; ++i) {{")
        lines.append(f"    data[{at} + i] = outputs_.{field}[i];")
        lines.append("  }")
        at += size
    return "\n".join(lines)


def _status_label(api: BlockApi) -> str:
    names = ["status"] + [f"{field}[{i}]" for field, size in api.status_signals for i in range(size)]
    return ", ".join(names)


def _substitutions(api: BlockApi, version: str, config: str) -> dict[str, str]:
    rate = 1.0 / api.sample_period
    return {
        "@PACKAGE@": api.package,
        "@CLASS@": api.class_name,
        "@NAME@": api.name,
        "@GUARD@": f"{api.package.upper()}__{api.package.upper()}_HPP_",
        "@VERSION@": version,
        "@CONFIG@": config,
        "@JOINTS@": str(len(api.joints)),
        "@JOINT_NAMES@": ", ".join(f'"{j}"' for j in api.joints),
        "@SAMPLE_PERIOD@": _cpp_double(api.sample_period),
        "@RATE@": str(round(rate)) if abs(rate - round(rate)) < 1e-9 else repr(rate),
        "@CONTROLLER@": api.package,
        "@ERROR_MASK@": api.error_mask or "~0",
        "@INPUT_Q@": api.input_q,
        "@INPUT_V@": api.input_v,
        "@OUTPUT_TAU@": api.output_tau,
        "@DECLARE_PARAMETERS@": "\n".join(_declare(t) for t in api.tunables),
        "@READ_PARAMETERS@": "\n".join(_read(t) for t in api.tunables),
        "@STATUS_SIZE@": str(1 + sum(size for _, size in api.status_signals)),
        "@STATUS_FILL@": _status_fill(api),
        "@STATUS_LABEL@": _status_label(api),
        "@YAML_PARAMETERS@": "\n".join(_yaml(t) for t in api.tunables),
        "@EXACT_FP_FLAGS@": " ".join(EXACT_FP_FLAGS),
    }


def _fill(template: str, substitutions: dict[str, str]) -> str:
    text = resources.files(_TEMPLATES).joinpath(template).read_text()
    for key, value in substitutions.items():
        text = text.replace(key, value)
    return text


def write_package(api: BlockApi, block_dir: str | Path, version: str, config: str) -> Path:
    """Write the ros2_control package of the block exported in ``block_dir`` (its ``include/``
    and ``src/``) to ``block_dir/ros2/<name>_controller``; returns that folder."""
    block_dir = Path(block_dir)
    header = block_dir / "include" / f"{api.name}.h"
    if not header.is_file():
        raise ConfigError(f"no block header {header}: run tarek export-controller first")
    if api.sample_period <= 0 or not api.joints:
        raise ConfigError(f"block {api.name}: needs joints and a positive sample period")
    subs = _substitutions(api, version, config)
    package = block_dir / "ros2" / api.package
    for sub in ("include/" + api.package, "src", "block"):
        (package / sub).mkdir(parents=True, exist_ok=True)
    files = {
        "package.xml": "package.xml",
        "CMakeLists.txt": "CMakeLists.txt",
        f"{api.package}.xml": "plugin.xml",
        f"include/{api.package}/{api.package}.hpp": "controller.hpp",
        f"src/{api.package}.cpp": "controller.cpp",
        "controllers.yaml": "controllers.yaml",
    }
    for target, template in files.items():
        (package / target).write_text(_fill(template, subs))
    for sub in ("include", "src"):
        shutil.copytree(block_dir / sub, package / "block" / sub, dirs_exist_ok=True)
    return package
