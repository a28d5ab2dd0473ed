"""VDIF: export of RINGS recordings for VLBI correlators, one module per part of the format
as baseband lays out its formats: the header table (:mod:`.header`), the frame geometry and
time stamps (:mod:`.frames`), the sample conversion and payload packing (:mod:`.payload`),
and the exporter (:mod:`.export`)."""

from rings_payload.recording.vdif.export import export_vdif
from rings_payload.recording.vdif.frames import BITS_ACCEPTED, MAX_PAYLOAD_BYTES
from rings_payload.recording.vdif.header import (
    HEADER_BYTES,
    HEADER_FIELDS,
    VDIF_HEADER,
    pack_headers,
    station_code,
    unpack_headers,
)
from rings_payload.recording.vdif.payload import RMS_SAMPLES, Quantiser, pack_payload

__all__ = ["BITS_ACCEPTED", "HEADER_BYTES", "HEADER_FIELDS", "MAX_PAYLOAD_BYTES",
           "RMS_SAMPLES", "VDIF_HEADER", "Quantiser", "export_vdif", "pack_headers",
           "pack_payload", "station_code", "unpack_headers"]
