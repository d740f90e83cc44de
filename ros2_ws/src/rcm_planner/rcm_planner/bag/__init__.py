"""Bags: rosbag2 (MCAP storage) writing, reading and repair without ROS (writer, reader, repair),
replay over ROS (replay), offline analysis (inspection) and the `rcm` subcommands (cli)."""

from .definitions import DefinitionError, message_definition, type_hash
from .reader import BagMessage, BagReader
from .repair import RepairReport, repair_bag
from .writer import BagError, BagWriter, Topic, qos_profile

__all__ = [
    "DefinitionError",
    "message_definition",
    "type_hash",
    "BagMessage",
    "BagReader",
    "RepairReport",
    "repair_bag",
    "BagError",
    "BagWriter",
    "Topic",
    "qos_profile",
]
