"""Tests of suspopt.hysteresis."""
