"""The reference device in C (``device/`` at the top of the repository): the header it
is built with, generated from the Python layouts, and its build with the system's ``cc``."""
