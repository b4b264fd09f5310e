"""Tests of suspopt.mpc."""
