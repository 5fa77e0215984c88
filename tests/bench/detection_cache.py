# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The campaign's detection cache: what the trackers of one scene consume, in one zip file, so
that a tracker can be rescored without the recordings (campaign.py --retrack).

A cache file ID.zip (deflated) holds
    info.json       the scene's campaign record (class, seed, geometry, simulation and replay
                    times; campaign.build_scene's info)
    configs.json    {subset: the ResolvedConfig the replay's trackers of that subset took}
                    ("all" = every receiver; 3-receiver scenes also each 2-receiver subset)
    scenario.yml, truth.csv (and scenario_<subset>.yml)   the scene's files as simulated
    detections.bin  every detections message the receivers' detectors (and calibrators)
                    published, in the order one recorder received them: per message a 4-byte
                    little-endian length and pmt.serialize_str(msg)
    receivers.json  the receiver name of each message, in the same order

Messages are kept as the serialized PMT (not decoded records) so that the offline tracker
decodes them with the same codec (detection.from_pmt) as the tracker block does.
"""

import dataclasses
import json
import os
import struct
import threading
import zipfile

import pmt

FORMAT = 1


def config_to_json(config):
    """A config.ResolvedConfig as plain JSON types (floats round-trip exactly)."""
    return dataclasses.asdict(config)


def config_from_json(d):
    from gnuradio.bistatic.config import DetectorGrid, Receiver, ResolvedConfig
    d = dict(d)
    d["receivers"] = [Receiver(**r) for r in d["receivers"]]
    d["detector"] = DetectorGrid(**d["detector"])
    return ResolvedConfig(**d)


def pack_messages(blobs):
    """Serialized PMTs (bytes) -> one length-prefixed byte string."""
    return b"".join(struct.pack("<I", len(b)) + b for b in blobs)


def unpack_messages(data):
    """pack_messages' inverse; a truncated stream is a ValueError."""
    out, i = [], 0
    while i < len(data):
        if i + 4 > len(data):
            raise ValueError("detections.bin: truncated length")
        (n,) = struct.unpack_from("<I", data, i)
        i += 4
        if i + n > len(data):
            raise ValueError("detections.bin: truncated message")
        out.append(data[i:i + n])
        i += n
    return out


def receiver_of(msg):
    """The receiver name of a detections PMT dict ('' when it has none)."""
    v = pmt.dict_ref(msg, pmt.intern("receiver"), pmt.PMT_NIL)
    return "" if pmt.is_null(v) or v == pmt.PMT_NIL else str(pmt.to_python(v))


@dataclasses.dataclass
class SceneCache:
    """One scene's cache, in memory: info, configs {subset: ResolvedConfig}, files {name:
    text} (scenario ymls, truth.csv), messages [serialized PMT bytes], receivers [name per
    message]."""

    info: dict
    configs: dict
    files: dict
    messages: list
    receivers: list

    def detections(self, names=None):
        """The PMT messages (deserialized) of the receivers `names` (all if None), in order."""
        keep = None if names is None else set(names)
        return [pmt.deserialize_str(b) for b, r in zip(self.messages, self.receivers)
                if keep is None or r in keep]


def write(path, cache):
    tmp = path + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("format", str(FORMAT))
        z.writestr("info.json", json.dumps(cache.info, indent=1))
        z.writestr("configs.json", json.dumps({k: config_to_json(c)
                                               for k, c in cache.configs.items()}, indent=1))
        for name, text in cache.files.items():
            z.writestr(name, text)
        z.writestr("detections.bin", pack_messages(cache.messages))
        z.writestr("receivers.json", json.dumps(cache.receivers))
    os.replace(tmp, path)   # a cache file is whole or absent


def read(path):
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            fmt = int(z.read("format")) if "format" in names else None
            if fmt != FORMAT:
                raise ValueError(f"{path}: cache format {fmt}, this reader knows {FORMAT}")
            info = json.loads(z.read("info.json"))
            configs = {k: config_from_json(v)
                       for k, v in json.loads(z.read("configs.json")).items()}
            files = {n: z.read(n).decode() for n in names
                     if n.endswith(".yml") or n.endswith(".csv")}
            messages = unpack_messages(z.read("detections.bin"))
            receivers = json.loads(z.read("receivers.json"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a detection cache ({e})") from None
    if len(receivers) != len(messages):
        raise ValueError(f"{path}: {len(messages)} messages but {len(receivers)} receiver names")
    return SceneCache(info, configs, files, messages, receivers)


def recorder(n_upstream):
    """A GR block that keeps every message on its ``detections`` port (serialized, with its
    receiver) until the last of n_upstream upstream blocks is done: .messages, .receivers."""
    from gnuradio import gr

    class detection_recorder(gr.basic_block):
        def __init__(self):
            gr.basic_block.__init__(self, name="detection_recorder", in_sig=None, out_sig=None)
            self.messages, self.receivers = [], []
            self.lock = threading.Lock()
            self._done = 0
            self.message_port_register_in(pmt.intern("detections"))
            self.set_msg_handler(pmt.intern("detections"), self.handle)
            self.set_msg_handler(pmt.intern("system"), self.handle_system)

        def handle(self, msg):
            with self.lock:
                self.messages.append(pmt.serialize_str(msg))
                self.receivers.append(receiver_of(msg))

        def _drain(self):
            port = pmt.intern("detections")
            while (queued := self.gateway.delete_head_nowait(port)) is not None:
                self.handle(queued)

        def handle_system(self, msg):
            # like the tracker block: finished only when every receiver's detector is done
            if pmt.is_pair(msg) and pmt.eqv(pmt.car(msg), pmt.intern("done")):
                self._done += 1
                if self._done < n_upstream:
                    return
                self._drain()
            self.system_handler(msg)

        def stop(self):
            self._drain()
            return True

    return detection_recorder()
