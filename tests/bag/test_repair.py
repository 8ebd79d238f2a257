"""`tract repair`: damaged and unfinished MCAP files rewritten from their readable records."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tract_estimator.bag.errors import BagError, OutputError
from tract_estimator.bag.repair import repair_bag, repaired_path
from tract_estimator.config.params_file import load_params
from tract_estimator.replay import replay_offline

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / 'bags' / 'shifts_all_gears.mcap'
PARAMS = REPO / 'config' / 'gillespie_rwd.yaml'
Message = tuple[str, int, int, bytes]


def _messages(path: Path) -> list[Message]:
    """(topic, log time, publish time, data) in log-time order, as mcap's reader gives them."""
    with path.open('rb') as stream:
        reader = make_reader(stream)
        assert reader.get_summary() is not None
        return [(channel.topic, message.log_time, message.publish_time, bytes(message.data))
                for _, channel, message in reader.iter_messages(log_time_order=True)]


def _copy(tmp_path: Path, name: str = 'bag.mcap') -> Path:
    path = tmp_path / name
    shutil.copyfile(BAG, path)
    return path


def test_truncated_file_keeps_every_complete_chunk(tmp_path: Path) -> None:
    """A file cut short: the messages of its complete chunks, in a file with a summary."""
    path = _copy(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 3 // 4])
    cut = path.read_bytes()
    summary = repair_bag(path)
    out = tmp_path / 'bag.repaired.mcap'
    assert summary.output == out and summary.tail_bytes > 0 and not summary.complete
    repaired = _messages(out)
    assert 0 < len(repaired) == summary.messages < len(_messages(BAG))
    assert repaired == _messages(BAG)[:len(repaired)]
    assert path.read_bytes() == cut


def test_file_without_summary_is_rewritten_whole(tmp_path: Path) -> None:
    """A file that ends after its data section (no summary, no footer) loses no message."""
    path = _copy(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[:data.rindex(b'\x0f\x04\x00\x00\x00\x00\x00\x00\x00')])
    summary = repair_bag(path, tmp_path / 'fixed.mcap')
    assert summary.tail_bytes == 0
    assert _messages(tmp_path / 'fixed.mcap') == _messages(BAG)


def test_damaged_chunk_is_left_out_and_reported(tmp_path: Path) -> None:
    """A chunk failing its CRC is dropped whole; the other chunks are kept."""
    path = _copy(tmp_path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    summary = repair_bag(path)
    assert len(summary.chunks_dropped) == 1 and 'CRC' in summary.chunks_dropped[0]
    kept = _messages(summary.output)
    assert 0 < len(kept) < len(_messages(BAG))
    assert set(kept) < set(_messages(BAG))


def test_damaged_summary_replays_again_after_repair(tmp_path: Path) -> None:
    """A byte flipped in the summary's schema: the replay refuses it, the repaired file replays."""
    path = _copy(tmp_path)
    data = bytearray(path.read_bytes())
    data[data.rindex(b'frame_id') + 1] ^= ord('r') ^ ord('W')  # 'fWame_id', as in issue 12
    path.write_bytes(bytes(data))
    params = load_params(PARAMS)
    with pytest.raises(BagError, match='summary section is damaged'):
        replay_offline(path, params, tmp_path / 'out.mcap')
    repaired = repair_bag(path).output
    expected = replay_offline(BAG, params, tmp_path / 'expected.mcap')
    got = replay_offline(repaired, params, tmp_path / 'out.mcap')
    assert dataclasses.replace(got, bag=expected.bag, output=expected.output) == expected
    assert (tmp_path / 'out.mcap').read_bytes() == (tmp_path / 'expected.mcap').read_bytes()


def test_in_place_only_when_asked(tmp_path: Path) -> None:
    """The input is never the output unless in_place; in place it is replaced whole."""
    path = _copy(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 3 // 4])
    with pytest.raises(OutputError, match='is the input'):
        repair_bag(path, path)
    summary = repair_bag(path, in_place=True)
    assert summary.output == path
    assert len(_messages(path)) == summary.messages
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ['bag.mcap']


def test_not_an_mcap_file_is_a_bag_error(tmp_path: Path) -> None:
    """Nothing is written for a file that is not MCAP at all."""
    path = tmp_path / 'notes.mcap'
    path.write_text('not a bag')
    with pytest.raises(BagError, match='not an MCAP file'):
        repair_bag(path)
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ['notes.mcap']


def test_repaired_name_of_a_killed_runs_temporary_file() -> None:
    """`x.mcap` -> `x.repaired.mcap`; our `.out.mcap.<hex>.partial` -> `out.repaired.mcap`."""
    assert repaired_path(Path('/d/x.mcap')) == Path('/d/x.repaired.mcap')
    assert repaired_path(Path('/d/x')) == Path('/d/x.repaired.mcap')
    assert repaired_path(Path('/d/.out.mcap.0123abcd.partial')) == Path('/d/out.repaired.mcap')
