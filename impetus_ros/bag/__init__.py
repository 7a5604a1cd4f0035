"""Rosbag2 output: a raw recorder and an inspector (info, preview plots, reindex)."""
