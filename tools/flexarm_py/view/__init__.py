"""A run in Foxglove, played back or live (README "Seeing the arm"): the WebSocket server side."""
