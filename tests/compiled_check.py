"""The same work in this process and in a pure-Python one, for ``tests/test_compiled.py``.

``python -m tests.compiled_check replay OUT_DIR`` replays every committed bag into ``OUT_DIR``
(as ``tract replay`` does, with each bag's parameter file, in both friction modes) and prints
the build it ran on. ``python -m tests.compiled_check worker`` answers one JSON line per input
stream on standard input with the estimator's outputs, exactly (:func:`run_stream`). With
``TRACT_ESTIMATOR_PURE_PYTHON=1`` in its environment the child runs the Python source.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tract_estimator.compiled import build_status
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.core.friction import FrictionMode
from tract_estimator.messages.outputs import encode_outputs
from tract_estimator.replay import ReplaySettings, replay_offline
from tract_estimator.runtime import (
    Estimator,
    EstimatorSettings,
    GearSample,
    TorqueSample,
    WheelSpeedSample,
)

REPO = Path(__file__).resolve().parents[1]
MODES = tuple(FrictionMode)


def committed_bags() -> list[tuple[Path, Path]]:
    """Every committed bag with the parameter file it is replayed with."""
    pairs = []
    for bag in sorted((REPO / 'bags').glob('*.mcap')):
        expected = json.loads(bag.with_suffix('.expected.json').read_text(encoding='utf-8'))
        pairs.append((bag, REPO / expected['params']))
    pairs.extend((bag, bag.with_suffix('.yaml'))
                 for bag in sorted((REPO / 'bags' / 'independent').glob('*.mcap')))
    return pairs


def output_name(bag: Path, mode: FrictionMode) -> str:
    """The file name of one replay's output bag."""
    return f'{bag.parent.name}-{bag.stem}-{mode.value}.mcap'


def replay_all(out_dir: Path) -> list[str]:
    """Replay every committed bag in every friction mode into ``out_dir``; the file names.

    Each replay's summary goes beside its bag as the JSON text ``tract replay --json`` prints.
    """
    names = []
    for bag, params_path in committed_bags():
        settings = load_settings(params_path)
        for mode in MODES:
            estimator = dataclasses.replace(
                settings, friction=dataclasses.replace(settings.friction, mode=mode))
            name = output_name(bag, mode)
            summary = replay_offline(bag, load_params(params_path), out_dir / name,
                                     settings=ReplaySettings(estimator=estimator))
            document = dict(summary.as_dict(), output=name)
            (out_dir / name).with_suffix('.json').write_text(json.dumps(document, indent=2))
            names.append(name)
    return names


def run_stream(request: dict[str, Any]) -> list[str]:
    """The outputs of one input stream, each as the exact text of its record and reasons.

    ``request``: ``params`` (a parameter file), ``mode`` (friction mode) and ``inputs``, a list
    of ``["torque", stamp_ns, value]``, ``["gear", stamp_ns, gear]`` or
    ``["wheels", stamp_ns, [fl, fr, rl, rr]]``; floats may be the strings ``nan``, ``inf``.
    Each wheel-speed input gives one line: the record's repr (floats round-trip exactly),
    the hex of every output message and the status reasons.
    """
    estimator = Estimator(load_params(request['params']), EstimatorSettings(
        friction=dataclasses.replace(EstimatorSettings().friction,
                                     mode=FrictionMode(request['mode']))))
    lines = []
    for kind, stamp, value in request['inputs']:
        if kind == 'torque':
            estimator.on_engine_torque(TorqueSample(int(stamp), float(value)))
        elif kind == 'gear':
            estimator.on_gear(GearSample(int(stamp), int(value)))
        else:
            speeds = [float(speed) for speed in value]
            output = estimator.on_wheel_speeds(WheelSpeedSample(
                int(stamp), (speeds[0], speeds[1], speeds[2], speeds[3])))
            messages = encode_outputs(output.record, 'base_link')
            lines.append(' | '.join([repr(output.record), *output.reasons,
                                     *(data.hex() for data in messages.values())]))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """``replay OUT_DIR`` or ``worker``, as the module docstring says."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    print(build_status(), flush=True)
    if arguments[:1] == ['replay']:
        replay_all(Path(arguments[1]))
        return 0
    if arguments[:1] == ['worker']:
        for line in sys.stdin:
            print(json.dumps(run_stream(json.loads(line))), flush=True)
        return 0
    print(f'usage: python -m tests.compiled_check replay OUT_DIR | worker; got {arguments}',
          file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
