"""Tests of suspopt.control."""
