"""The per-sample view of a run: view topics, Foxglove/PlotJuggler layouts,
the live server.
"""
