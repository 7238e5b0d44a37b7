"""Recordings in rosbag2's MCAP format, readable by ``ros2 bag`` and by any MCAP reader.

:class:`BagWriter` writes one ``.mcap`` file laid out as rosbag2's MCAP storage plugin
(rosbag2_storage_mcap) writes it:

- the MCAP header's profile is ``ros2``;
- one schema per message type, named like ``sensor_msgs/msg/JointState``, encoding
  ``ros2msg``, holding the type's full definition: its ``.msg`` file followed by each
  message type it depends on (recursively, each once) in a block opened by a line of 80
  ``=`` and a line ``MSG: pkg/Name``, as rosbag2's LocalMessageDefinitionSource composes it;
  the ``.msg`` files are read from the ament share folders of the installed packages;
- one channel per topic (a fully qualified name, ``/slider/joint_states``) with message
  encoding ``cdr`` and the metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash``
  (the type's RIHS01 hash from the package's type-description file);
- messages serialised to CDR by rclpy's own typesupport (``serialize_message``);
- at the end, the metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag's
  metadata (format version 9, as metadata.yaml holds it), which ``ros2 bag info`` shows.

:func:`read_bag` and :func:`bag_info` read a file back with the MCAP project's own reader and
ROS 2 decoder (``mcap`` and ``mcap-ros2-support``, neither of which uses this module or
rclpy), for tests and summaries.

Why ``mcap``: it is the MCAP format's reference Python implementation (chunking, indexes,
summary and CRCs that ``ros2 bag`` relies on for seeking); only the rosbag2 conventions
above are ours.
"""

import io
import json
import os
import re
import sys
import time

#: rosbag2's delimiter line before each dependency's definition.
DELIMITER = "=" * 80
#: rosbag2 metadata format version written (read by rosbag2 since Jazzy).
METADATA_VERSION = 9
#: rmw's infinite duration (INT64_MAX ns) as rosbag2 writes it in QoS profiles.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
_PRIMITIVES = frozenset(("bool", "byte", "char", "float32", "float64", "int8", "uint8",
                         "int16", "uint16", "int32", "uint32", "int64", "uint64", "string",
                         "wstring"))
# the type of a field or constant line: "pkg/Name[] name", "Name[<=3] name", "uint8 X=1"
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_/]*)(?:\[[^\]]*\])?\s+\S", re.MULTILINE)
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg|srv|action)/)?([A-Za-z][A-Za-z0-9_]*)$")
_RELIABILITY = ("reliable", "best_effort")
_DURABILITY = ("volatile", "transient_local")


class BagError(ValueError):
    """A bad argument or an unreadable definition; the message is one line."""


def _split_type(msg_type):
    """Return (package, namespace, name) of 'pkg/msg/Name' or 'pkg/Name'."""
    match = _TYPE_NAME.match(msg_type or "")
    if not match:
        raise BagError(f"msg_type: {msg_type!r} is not of the form 'package/msg/Name'")
    return match.group(1), match.group(2) or "msg", match.group(3)


def share_directory(package):
    """Return the ament share folder of ``package``.

    Looks in the prefixes of AMENT_PREFIX_PATH (through ament_index_python, as ``ros2``
    does) and then in this Python's prefix, where the PyPI ``ros-*`` wheels install their
    share folders and ament index without setting AMENT_PREFIX_PATH.
    """
    prefixes = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.search_paths import get_search_paths
        prefixes.extend(get_search_paths())
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        marker = os.path.join(prefix, "share", "ament_index", "resource_index", "packages",
                              package)
        if os.path.exists(marker):
            return os.path.join(prefix, "share", package)
    raise BagError(f"package {package!r} is not installed (looked in {os.pathsep.join(prefixes)})")


def _read_definition(msg_type):
    """Return the text of the .msg file of ``msg_type`` and its package."""
    package, namespace, name = _split_type(msg_type)
    path = os.path.join(share_directory(package), namespace, name + ".msg")
    try:
        with open(path, encoding="utf-8") as stream:
            return stream.read(), package
    except OSError:
        raise BagError(f"no message definition for {msg_type} ({path})") from None


def _dependencies(text, package):
    """Return the sorted message types that the .msg ``text`` of ``package`` uses."""
    deps = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD_TYPE.match(line)
        if not match:
            continue
        field_type = re.sub(r"<=\d+$", "", match.group(1))
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def message_definition(msg_type):
    """Return the full ``ros2msg`` definition of ``msg_type`` as rosbag2 stores it.

    The type's own .msg text, then, depth first and each type once, every message type it
    uses: a newline, the 80-character ``=`` delimiter line, ``MSG: pkg/Name`` and its text.
    """
    seen = set()

    def compose(name, depth):
        if depth > 50:
            raise BagError(f"message definition of {msg_type}: dependencies nest too deep")
        text, package = _read_definition(name)
        parts = [text]
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                parts.append(f"\n{DELIMITER}\nMSG: {dep}\n")
                parts.append(compose(dep, depth + 1))
        return "".join(parts)

    return compose(msg_type, 0)


def type_hash(msg_type):
    """Return the RIHS01 type hash of ``msg_type`` from its type-description file, or ''."""
    package, namespace, name = _split_type(msg_type)
    path = os.path.join(share_directory(package), namespace, name + ".json")
    full = f"{package}/{namespace}/{name}"
    try:
        with open(path, encoding="utf-8") as stream:
            hashes = json.load(stream).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    return next((h["hash_string"] for h in hashes if h.get("type_name") == full), "")


def type_name_of(ros_message):
    """Return 'pkg/msg/Name' of an rclpy message object or class."""
    cls = ros_message if isinstance(ros_message, type) else type(ros_message)
    module = cls.__module__.split(".")
    if len(module) < 2 or module[1] not in ("msg", "srv", "action"):
        raise BagError(f"{cls.__name__} is not a generated ROS 2 message class")
    return f"{module[0]}/{module[1]}/{cls.__name__}"


def qos_profile(reliability="reliable", durability="volatile", depth=10):
    """Return one offered QoS profile as rosbag2 (metadata version 9) writes it."""
    if reliability not in _RELIABILITY:
        raise BagError(f"reliability: {reliability!r} must be one of {', '.join(_RELIABILITY)}")
    if durability not in _DURABILITY:
        raise BagError(f"durability: {durability!r} must be one of {', '.join(_DURABILITY)}")
    if not isinstance(depth, int) or depth < 1:
        raise BagError(f"depth: {depth!r} must be an integer >= 1")
    return {"history": "keep_last", "depth": depth, "reliability": reliability,
            "durability": durability, "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE), "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False}


def _yaml(data):
    import yaml
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def _topic_name(topic):
    if not isinstance(topic, str) or not re.match(r"^/?[A-Za-z_~{][A-Za-z0-9_/{}~]*$", topic) \
            or "//" in topic or topic.endswith("/"):
        raise BagError(f"topic: {topic!r} is not a valid ROS 2 topic name")
    return topic if topic.startswith("/") else "/" + topic


class BagWriter:
    """Write a rosbag2 MCAP file; use as a context manager or call :meth:`close`.

    ``path`` is the ``.mcap`` file to create (its folder is created; an existing file is
    replaced). ``compression`` is the chunk compression: ``zstd`` (default, as rosbag2's
    ``zstd_fast`` preset), ``lz4`` or ``none`` (rosbag2's own default).
    """

    def __init__(self, path, compression="zstd", ros_distro=None):
        """Open ``path`` and write the MCAP header."""
        from mcap.writer import CompressionType, Writer
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                 "none": CompressionType.NONE}
        if compression not in kinds:
            raise BagError(f"compression: {compression!r} must be one of {', '.join(kinds)}")
        if not str(path).endswith(".mcap"):
            raise BagError(f"path: {path!r} must end in .mcap")
        self.path = os.path.abspath(path)
        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        self.ros_distro = ros_distro or os.environ.get("ROS_DISTRO", "kilted")
        self._stream = open(self.path, "wb")
        self._writer = Writer(self._stream, compression=kinds[compression])
        from inertial_slider_ros import __version__
        self._writer.start(profile="ros2", library=f"inertial_slider_ros {__version__}")
        self._schemas = {}      # msg_type -> schema id
        self._topics = {}       # topic -> dict(channel, type, qos, count, sequence)
        self._start = None
        self._end = None
        self._closed = False

    def add_topic(self, topic, msg_type, reliability="reliable", durability="volatile",
                  depth=10):
        """Declare ``topic`` with its type and offered QoS; return its channel id.

        :meth:`write` declares unknown topics itself with the default (reliable, volatile,
        depth 10) QoS; call this first for another QoS (``ros2 bag play`` offers it).
        """
        self._check_open()
        name = _topic_name(topic)
        _split_type(msg_type)
        if name in self._topics:
            known = self._topics[name]["type"]
            if known != msg_type:
                raise BagError(f"topic {name}: already recorded as {known}, not {msg_type}")
            return self._topics[name]["channel"]
        qos = [qos_profile(reliability, durability, depth)]
        if msg_type not in self._schemas:
            definition = message_definition(msg_type)
            self._schemas[msg_type] = self._writer.register_schema(
                name=msg_type, encoding="ros2msg", data=definition.encode("utf-8"))
        channel = self._writer.register_channel(
            topic=name, message_encoding="cdr", schema_id=self._schemas[msg_type],
            metadata={"offered_qos_profiles": _yaml(qos).strip(),
                      "topic_type_hash": type_hash(msg_type)})
        self._topics[name] = {"channel": channel, "type": msg_type, "qos": qos, "count": 0,
                              "hash": type_hash(msg_type)}
        return channel

    def write(self, topic, msg_type, ros_message, log_time_ns, publish_time_ns=None):
        """Serialise ``ros_message`` (an rclpy message of ``msg_type``) to CDR and record it.

        ``log_time_ns`` is the receive time in ns since the epoch (what ``ros2 bag`` orders
        and plays by); ``publish_time_ns`` defaults to it. ``msg_type`` may be None: then the
        message's own type is used.
        """
        from rclpy.serialization import serialize_message
        actual = type_name_of(ros_message)
        if msg_type is None:
            msg_type = actual
        elif actual != msg_type:
            raise BagError(f"msg_type: {msg_type} given for a {actual} message")
        self.write_serialized(topic, msg_type, serialize_message(ros_message), log_time_ns,
                              publish_time_ns)

    def write_serialized(self, topic, msg_type, data, log_time_ns, publish_time_ns=None):
        """Record CDR bytes ``data`` of ``msg_type`` (e.g. from a raw subscription)."""
        self._check_open()
        if not isinstance(log_time_ns, int) or log_time_ns < 0:
            raise BagError(f"log_time_ns: {log_time_ns!r} must be an integer >= 0 (ns)")
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        if not isinstance(publish, int) or publish < 0:
            raise BagError(f"publish_time_ns: {publish!r} must be an integer >= 0 (ns)")
        self.add_topic(topic, msg_type)
        entry = self._topics[_topic_name(topic)]
        entry["count"] += 1
        self._writer.add_message(channel_id=entry["channel"], log_time=log_time_ns,
                                 data=bytes(data), publish_time=publish,
                                 sequence=entry["count"])
        self._start = log_time_ns if self._start is None else min(self._start, log_time_ns)
        self._end = log_time_ns if self._end is None else max(self._end, log_time_ns)

    @property
    def counts(self):
        """Messages written so far, per topic."""
        return {topic: entry["count"] for topic, entry in self._topics.items()}

    def metadata(self):
        """Return the rosbag2 bag metadata (the ``serialized_metadata`` mapping)."""
        start = self._start or 0
        duration = (self._end - self._start) if self._start is not None else 0
        total = sum(self.counts.values())
        name = os.path.basename(self.path)
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": entry["type"],
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": entry["qos"],
                                    "type_description_hash": entry["hash"]},
                 "message_count": entry["count"]}
                for topic, entry in self._topics.items()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": None,
            "ros_distro": self.ros_distro,
        }

    def close(self):
        """Write the rosbag2 metadata record, the MCAP summary and footer; close the file."""
        if self._closed:
            return
        self._writer.add_metadata("rosbag2",
                                  {"serialized_metadata": _yaml(self.metadata()).strip()})
        self._writer.finish()
        self._stream.close()
        self._closed = True

    def _check_open(self):
        if self._closed:
            raise BagError(f"{self.path}: the bag is closed")

    def __enter__(self):
        """Return the writer."""
        return self

    def __exit__(self, *exc):
        """Close the bag (also after an error, so that what was written stays readable)."""
        self.close()


class BagRecorder:
    """Record live topics into a :class:`BagWriter`, as ``ros2 bag record`` does.

    ``topics`` is a list of ``(topic, message class, QoS profile or depth)``; each gets a
    raw subscription on ``node`` (the CDR bytes are stored unchanged, nothing is decoded)
    and each message is logged at its receive time on the system clock (ns since the
    epoch), rosbag2's log time. Topic names are resolved against the node's namespace.
    """

    def __init__(self, node, writer, topics):
        """Subscribe ``node`` to ``topics`` and write what arrives with ``writer``."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        self.writer = writer
        self.node = node
        self.subscriptions = []
        for topic, msg_class, qos in topics:
            profile = qos if isinstance(qos, QoSProfile) else QoSProfile(depth=int(qos))
            name = node.resolve_topic_name(topic)
            msg_type = type_name_of(msg_class)
            writer.add_topic(
                name, msg_type,
                reliability=("best_effort" if profile.reliability ==
                             ReliabilityPolicy.BEST_EFFORT else "reliable"),
                durability=("transient_local" if profile.durability ==
                            DurabilityPolicy.TRANSIENT_LOCAL else "volatile"),
                depth=max(1, profile.depth))
            self.subscriptions.append(node.create_subscription(
                msg_class, topic, self._callback(name, msg_type), profile, raw=True))

    def _callback(self, name, msg_type):
        def record(data):
            self.writer.write_serialized(name, msg_type, data, time.time_ns())
        return record

    def destroy(self):
        """Drop the subscriptions (the writer stays open: close it yourself)."""
        for subscription in self.subscriptions:
            self.node.destroy_subscription(subscription)
        self.subscriptions = []


def read_bag(path):
    """Return ``{topic: [decoded message, ...]}`` of an MCAP file, in log-time order.

    Decodes with mcap-ros2-support's decoder, which parses each channel's ``ros2msg``
    schema text itself and reads CDR without rclpy: an independent check of what
    :class:`BagWriter` wrote. The messages are that decoder's objects (fields as attributes).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    topics = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(
                log_time_order=True):
            topics.setdefault(channel.topic, []).append(decoded)
    return topics


def bag_info(path):
    """Return a summary of an MCAP file: profile, schemas, channels, counts, metadata."""
    from mcap.reader import make_reader
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
    stats = summary.statistics
    return {
        "profile": header.profile,
        "library": header.library,
        "schemas": {s.name: {"encoding": s.encoding, "text": s.data.decode("utf-8")}
                    for s in summary.schemas.values()},
        "channels": {c.topic: {"message_encoding": c.message_encoding,
                               "type": summary.schemas[c.schema_id].name,
                               "metadata": dict(c.metadata),
                               "count": stats.channel_message_counts.get(c.id, 0)}
                     for c in summary.channels.values()},
        "message_count": stats.message_count,
        "start_ns": stats.message_start_time,
        "end_ns": stats.message_end_time,
        "metadata": metadata,
    }


def _format_info(info, out):
    print(f"profile: {info['profile']}  messages: {info['message_count']}  "
          f"duration: {(info['end_ns'] - info['start_ns']) * 1e-9:.3f} s", file=out)
    for topic, channel in sorted(info["channels"].items()):
        print(f"  {topic}  {channel['type']}  {channel['count']} messages", file=out)


def main(argv=None):
    """``python -m inertial_slider_ros.harness.bag FILE.mcap``: print what a bag holds."""
    import argparse
    parser = argparse.ArgumentParser(description="Summarise a rosbag2 MCAP recording "
                                     "(topics, types, message counts).")
    parser.add_argument("bag", help="the .mcap file")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    if not os.path.isfile(args.bag):
        parser.error(f"bag: {args.bag} is not a file")
    try:
        info = bag_info(args.bag)
    except Exception as error:  # mcap raises several kinds for a damaged file
        parser.exit(1, f"bag: {args.bag} is not a readable MCAP file ({error})\n")
    if args.json:
        for schema in info["schemas"].values():
            schema.pop("text")
        print(json.dumps(info, indent=1))
    else:
        buffer = io.StringIO()
        _format_info(info, buffer)
        print(buffer.getvalue(), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
