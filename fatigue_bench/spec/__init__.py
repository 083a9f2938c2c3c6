"""The neutral bottom layer: declarative layouts and the statistics catalogue.

Nothing here imports the rest of the package, so every layer may use it.
"""
