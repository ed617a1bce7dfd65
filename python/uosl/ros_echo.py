"""``ros2 topic echo`` in Python, for a machine that has rclpy from PyPI and no ROS CLI
(docs/ros.md 6).

    python -m uosl.ros_echo TOPIC [--count N] [--field PATH] [--timeout S]

It finds the topic's type on the graph, subscribes, and prints each message as ``ros2 topic
echo`` does (YAML, ``---`` between messages), or only the field ``PATH`` (``pose.pose.position``).
A topic that does not appear within ``--timeout`` seconds, or a field the message does not have,
is an error naming it (exit 2).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time


def message_class(type_name: str):
    """The Python class of a ROS type name as the graph gives it (``nav_msgs/msg/Odometry``)."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def field_of(msg, path: str):
    """The field ``a.b.c`` of ``msg``, or a ``KeyError`` naming the part it lacks."""
    value = msg
    for part in path.split(".") if path else []:
        if not hasattr(value, "get_fields_and_field_types") or part not in value.get_fields_and_field_types():
            raise KeyError(f"--field {path}: {type(value).__name__} has no field {part!r}")
        value = getattr(value, part)
    return value


def to_yaml(value, indent: int = 0) -> str:
    """A message (or a field of one) as ``ros2 topic echo`` prints it."""
    pad = "  " * indent
    if hasattr(value, "get_fields_and_field_types"):
        lines = []
        for name in value.get_fields_and_field_types():
            v = getattr(value, name)
            if hasattr(v, "get_fields_and_field_types"):
                lines.append(f"{pad}{name}:")
                lines.append(to_yaml(v, indent + 1))
            elif _is_sequence(v):
                if len(v) == 0:
                    lines.append(f"{pad}{name}: []")
                else:
                    lines.append(f"{pad}{name}:")
                    lines.append(_sequence(v, indent))
            else:
                lines.append(f"{pad}{name}: {_scalar(v)}")
        return "\n".join(lines)
    if _is_sequence(value):
        return _sequence(value, indent - 1 if indent else 0)
    return f"{pad}{_scalar(value)}"


def _is_sequence(v) -> bool:
    return not isinstance(v, (str, bytes)) and hasattr(v, "__len__") and hasattr(v, "__iter__")


def _sequence(v, indent: int) -> str:
    pad = "  " * indent
    lines = []
    for item in v:
        if hasattr(item, "get_fields_and_field_types"):
            inner = to_yaml(item, indent + 1).lstrip()
            lines.append(f"{pad}- {inner}")
        else:
            lines.append(f"{pad}- {_scalar(item)}")
    return "\n".join(lines)


def _scalar(v) -> str:
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()  # a numpy scalar of a numpy-backed array field
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return v if v else "''"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m uosl.ros_echo", description=__doc__.split("\n\n")[0])
    p.add_argument("topic")
    p.add_argument("--count", type=int, default=0, help="stop after N messages (0: never)")
    p.add_argument("--field", default="", help="print only this field (dotted path)")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the topic to appear, and then for each message")
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    if a.count < 0:
        p.error(f"--count {a.count}: 0 or more")
    import rclpy

    rclpy.init()
    node = rclpy.create_node("uosl_echo")
    try:
        deadline = time.monotonic() + a.timeout
        type_name = None
        while type_name is None:
            types = dict(node.get_topic_names_and_types())
            if a.topic in types:
                type_name = types[a.topic][0]
                break
            if time.monotonic() > deadline:
                print(f"python -m uosl.ros_echo: error: {a.topic}: no such topic on the graph "
                      f"within {a.timeout} s", file=sys.stderr)
                return 2
            rclpy.spin_once(node, timeout_sec=0.1)
        heard = []
        failure = []

        def on_message(m):
            try:
                text = to_yaml(field_of(m, a.field))
            except KeyError as e:
                failure.append(str(e.args[0]))
                return
            print(text, "---", sep="\n", flush=True)
            heard.append(1)

        node.create_subscription(message_class(type_name), a.topic, on_message, 10)
        last = time.monotonic()
        while not failure and (a.count == 0 or len(heard) < a.count):
            before = len(heard)
            rclpy.spin_once(node, timeout_sec=0.1)
            if len(heard) != before:
                last = time.monotonic()
            elif time.monotonic() - last > a.timeout:
                print(f"python -m uosl.ros_echo: error: {a.topic}: no message within {a.timeout} s",
                      file=sys.stderr)
                return 2
        if failure:
            print(f"python -m uosl.ros_echo: error: {failure[0]}", file=sys.stderr)
            return 2
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
