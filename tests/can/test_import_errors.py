"""``tract import-can`` on bad input: one-line errors (exit 2), problems counted, no half file."""

from __future__ import annotations

import json
from pathlib import Path

import can
import opendbc
import pytest

from tract_estimator.can import (
    ImportInterrupted,
    TireRadius,
    import_can_log,
    load_database,
    load_signal_map,
)
from tract_estimator.cli.main import main

from .cars import DRIVE_PARAMS, TIRE_RADIUS_M, Car, drive_frames, read_drive, toyota, write_log


@pytest.fixture(scope='module')
def car() -> Car:
    """The Toyota."""
    return toyota()


@pytest.fixture(scope='module')
def frames(car: Car) -> list[can.Message]:
    """The Toyota frames of the first second of the drive."""
    return list(drive_frames(car, read_drive(seconds=1.0)))


def _run(capsys: pytest.CaptureFixture[str], *arguments: str | Path) -> tuple[int, str, str]:
    code = main(['import-can', *(str(argument) for argument in arguments)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith('tract import-can: ')
    assert 'Traceback' not in err
    return lines[0]


def _files(directory: Path) -> set[str]:
    return {path.name for path in directory.iterdir()}


def test_bad_map_exits_2_naming_map_key_and_allowed_values(
        tmp_path: Path, car: Car, frames: list[can.Message],
        capsys: pytest.CaptureFixture[str]) -> None:
    """A frame the DBC lacks: exit 2, the map file, the key and close names; no output."""
    dbc, signal_map = car.write_files(tmp_path)
    signal_map.write_text(car.map_text.replace('frame: GAS_PEDAL', 'frame: GAS_PEDL'),
                          encoding='utf-8')
    log = write_log(tmp_path / 'drive.log', frames)
    before = _files(tmp_path)
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'out.mcap', '--params', DRIVE_PARAMS)
    assert code == 2
    line = _one_error_line(err)
    assert f'{signal_map}: engine_torque.frame: ' in line
    assert 'closest: GAS_PEDAL' in line
    assert _files(tmp_path) == before


def test_map_in_km_per_h_without_any_radius(tmp_path: Path, car: Car,
                                            frames: list[can.Message],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """Without --params and tire_radius_m, a km/h map is refused naming both."""
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.log', frames)
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'out.mcap')
    assert code == 2
    assert '--params FILE (vehicle.tire_radius_m) or tire_radius_m' in _one_error_line(err)


@pytest.mark.parametrize(('dbc_name', 'expected'), [
    pytest.param('hyundai_kia_generic.dbc', 'not a CAN database cantools can read: DBC: '
                 '"Invalid syntax at line', id='production-dbc-cantools-refuses'),
    pytest.param('missing.dbc', 'no such DBC file', id='missing'),
])
def test_bad_dbc_exits_2(tmp_path: Path, car: Car, frames: list[can.Message],
                         capsys: pytest.CaptureFixture[str], dbc_name: str,
                         expected: str) -> None:
    """A DBC cantools cannot parse (one of opendbc's own) or none at all: one line, exit 2."""
    _, signal_map = car.write_files(tmp_path)
    dbc = Path(opendbc.DBC_PATH) / dbc_name
    log = write_log(tmp_path / 'drive.log', frames)
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'out.mcap', '--params', DRIVE_PARAMS)
    assert code == 2
    line = _one_error_line(err)
    assert str(dbc) in line
    assert expected in line


@pytest.mark.parametrize(('name', 'content', 'expected'), [
    pytest.param('drive.log', None, 'no such log file', id='missing'),
    pytest.param('drive.log', b'', 'no CAN frame could be read as a candump log (the file is '
                 'empty)', id='empty'),
    pytest.param('drive.log', b'\x00\xff\x10 binary\nnot a frame\n', 'no CAN frame could be '
                 'read as a candump log (2 malformed lines, first line 1: malformed',
                 id='garbage'),
    pytest.param('drive.mf4', b'', "unknown log format '.mf4'", id='unsupported-format'),
    pytest.param('drive.blf', b'LOGX' + bytes(200), 'not a Vector BLF file', id='not-blf'),
])
def test_unreadable_log_exits_2_and_writes_nothing(
        tmp_path: Path, car: Car, capsys: pytest.CaptureFixture[str], name: str,
        content: bytes | None, expected: str) -> None:
    """Missing, empty, unparsable, unsupported: one line naming the log, no output file."""
    dbc, signal_map = car.write_files(tmp_path)
    log = tmp_path / name
    if content is not None:
        log.write_bytes(content)
    before = _files(tmp_path)
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'out.mcap', '--params', DRIVE_PARAMS)
    assert code == 2
    line = _one_error_line(err)
    assert f'{log}: {expected}' in line
    assert _files(tmp_path) == before


def test_unknown_frames_bad_lines_and_short_frames_are_counted_not_fatal(
        tmp_path: Path, car: Car, frames: list[can.Message],
        capsys: pytest.CaptureFixture[str]) -> None:
    """Frames not in the DBC, DBC frames unused, a short frame, bad lines: counted, exit 0."""
    dbc, signal_map = car.write_files(tmp_path)
    database = car.database()
    unused = database.get_message_by_name('BRAKE_MODULE')
    extra: list[can.Message] = []
    for frame in frames[:50]:
        extra.append(frame)
        extra.append(can.Message(timestamp=frame.timestamp, arbitration_id=0x7E8,
                                 is_extended_id=False, data=bytes(8)))
        extra.append(can.Message(timestamp=frame.timestamp, arbitration_id=unused.frame_id,
                                 is_extended_id=False, data=bytes(unused.length)))
    short = can.Message(timestamp=frames[50].timestamp, arbitration_id=0xAA,
                        is_extended_id=False, data=bytes(2))
    log = write_log(tmp_path / 'drive.log', [*extra, short, *frames[50:]])
    with log.open('a', encoding='utf-8') as file:
        file.write('this line is not a frame\n')
    out = tmp_path / 'out.mcap'
    code, stdout, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out', out,
                             '--params', DRIVE_PARAMS, '--json')
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary['unknown_frames'] == 50
    assert summary['frames_not_mapped'] == 50
    assert summary['decode_errors'] == 1
    assert summary['malformed_lines'] == 1
    assert summary['frames_decoded'] == len(frames)
    assert summary['frames_read'] == len(frames) + 101
    assert out.is_file()
    assert 'warning: 1 malformed lines skipped: line ' in err
    assert 'warning: 1 frames did not decode; last: WHEEL_SPEEDS (0xAA), 2 bytes' in err


def test_text_summary_names_counts_radius_and_time_span(
        tmp_path: Path, car: Car, frames: list[can.Message],
        capsys: pytest.CaptureFixture[str]) -> None:
    """The printed summary: frames, messages per input, the radius and where it came from."""
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.trc', frames)
    code, stdout, _ = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                           tmp_path / 'out.mcap', '--params', DRIVE_PARAMS)
    assert code == 0
    assert f'(PEAK TRC): {len(frames)} frames read, 0 malformed lines' in stdout
    assert '101 engine_torque, 11 gear, 101 wheel_speeds' in stdout
    assert f'radius {TIRE_RADIUS_M:g} m (vehicle.tire_radius_m of {DRIVE_PARAMS})' in stdout
    assert 'time span  1.000000 s, 2023-11-14T22:13:20.000000000Z' in stdout


def test_out_never_overwrites_the_log(tmp_path: Path, car: Car, frames: list[can.Message],
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """--out naming the log itself is refused and the log is left as it was."""
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.log', frames)
    content = log.read_bytes()
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out', log,
                        '--params', DRIVE_PARAMS)
    assert code == 2
    assert 'would overwrite the input' in _one_error_line(err)
    assert log.read_bytes() == content


def test_failed_import_keeps_the_previous_output(tmp_path: Path, car: Car,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """An existing OUT stays as it was when the import fails (the log has no frame)."""
    dbc, signal_map = car.write_files(tmp_path)
    out = tmp_path / 'out.mcap'
    out.write_bytes(b'previous result')
    log = tmp_path / 'drive.asc'
    log.write_text('date Tue Nov 14 22:13:20.000 2023\nbase hex  timestamps absolute\n',
                   encoding='utf-8')
    code, _, _ = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out', out,
                      '--params', DRIVE_PARAMS)
    assert code == 2
    assert out.read_bytes() == b'previous result'
    assert _files(tmp_path) == {'drive.asc', 'out.mcap', dbc.name, signal_map.name}


def test_bad_parameter_file_and_missing_output_directory(
        tmp_path: Path, car: Car, frames: list[can.Message],
        capsys: pytest.CaptureFixture[str]) -> None:
    """--params that is no parameter file, --out in a missing directory: exit 2 each."""
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.log', frames)
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'out.mcap', '--params', tmp_path / 'none.yaml')
    assert code == 2
    assert 'none.yaml' in err
    code, _, err = _run(capsys, log, '--dbc', dbc, '--map', signal_map, '--out',
                        tmp_path / 'no_dir' / 'out.mcap', '--params', DRIVE_PARAMS)
    assert code == 2
    assert 'does not exist' in _one_error_line(err)


def test_stopped_import_leaves_no_file(tmp_path: Path, car: Car,
                                       frames: list[can.Message]) -> None:
    """A stop request ends the import with ImportInterrupted and no file, temporary or final."""
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.blf', frames)
    database = load_database(dbc)
    loaded = load_signal_map(signal_map, database,
                             vehicle_tire_radius=TireRadius(TIRE_RADIUS_M, 'test'))
    before = _files(tmp_path)
    polls: list[int] = []

    def stop_after_ten() -> bool:
        polls.append(1)
        return len(polls) > 10

    with pytest.raises(ImportInterrupted):
        import_can_log(log, signal_map=loaded, database=database, out_path=tmp_path / 'o.mcap',
                       should_stop=stop_after_ten)
    assert _files(tmp_path) == before


def test_help_lists_the_formats(capsys: pytest.CaptureFixture[str]) -> None:
    """``tract import-can --help`` names the four formats and the options."""
    with pytest.raises(SystemExit) as done:
        main(['import-can', '--help'])
    assert done.value.code == 0
    text = capsys.readouterr().out
    for item in ('.log (candump log)', '.asc (Vector ASC)', '.blf (Vector BLF)',
                 '.trc (PEAK TRC)', '--dbc', '--map', '--params', '--namespace'):
        assert item in ' '.join(text.split())
