"""The one header/CRC check of the bridge (``hil_bridge.wire.frame_check``).

GIVEN one frame of the encoder, signed or not, and copies broken in one way each
WHEN checked at its magic byte
THEN a whole valid frame gives its length (the signature block included), every broken copy
the reason the stream parser counts it by, and a frame cut short "incomplete".
"""

from __future__ import annotations

from bridge_helpers import sensor

from hil_bridge import wire
from hil_bridge.codec import Encoder
from hil_bridge.signing import Signer, SigningState


def test_a_whole_frame_gives_its_length_and_a_cut_one_is_incomplete():
    f = Encoder(1, 200).sensor(sensor(1000))
    assert wire.frame_check(f, 0, len(f)) == len(f)
    assert wire.frame_check(b"junk" + f + b"tail", 4, len(f) + 8) == len(f)
    for cut in (1, 2, 9, 10, len(f) - 1):
        assert wire.frame_check(f, 0, cut) == wire.FRAME_INCOMPLETE


def test_a_signed_frame_counts_its_signature_block():
    signer = Signer(bytes(32), 3, SigningState(initial_timestamp=0))
    f = Encoder(1, 200, signer).sensor(sensor(1000))
    assert f[2] & wire.IFLAG_SIGNED
    assert wire.frame_check(f, 0, len(f)) == len(f) == f[1] + 12 + wire.SIGNATURE_LEN
    assert wire.frame_check(f, 0, len(f) - 1) == wire.FRAME_INCOMPLETE


def test_broken_frames_are_named_by_what_is_wrong():
    f = bytearray(Encoder(1, 200).sensor(sensor(1000)))
    bad_crc, bad_flags, unknown = bytearray(f), bytearray(f), bytearray(f)
    bad_crc[20] ^= 0x01
    bad_flags[2] = 0x02
    unknown[7:10] = (0xFF, 0xFF, 0xFF)
    n = len(f)
    assert wire.frame_check(bad_crc, 0, n) == wire.FRAME_BAD_CRC
    assert wire.frame_check(bad_flags, 0, n) == wire.FRAME_BAD_FLAGS
    assert wire.frame_check(bad_flags, 0, 3) == wire.FRAME_BAD_FLAGS  # known after 3 bytes
    assert wire.frame_check(unknown, 0, n) == wire.FRAME_UNKNOWN_MSGID
