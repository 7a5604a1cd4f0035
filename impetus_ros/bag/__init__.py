"""Rosbag2 output: a raw recorder and an inspector (info, preview plots, reindex)."""


class BagError(Exception):
    """A bag that cannot be used as asked; the message names it, says why and what to do."""
