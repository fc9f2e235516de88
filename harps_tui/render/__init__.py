"""Character canvases of the map and the cameras, drawn with numpy as text: no Textual app here."""
