"""Hypothesis strategies for physical parameters (SI units), passenger-car ranges."""

from hypothesis import strategies as st

sprung_mass = st.floats(150.0, 600.0)  # kg per corner
unsprung_mass = st.floats(20.0, 80.0)  # kg
spring_stiffness = st.floats(5e3, 1e5)  # N/m
tyre_stiffness = st.floats(1e5, 4e5)  # N/m
damping = st.floats(0.0, 1e4)  # N s/m
