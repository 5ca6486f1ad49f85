"""Faces of the project: plots and videos. Nothing below this layer imports it."""
