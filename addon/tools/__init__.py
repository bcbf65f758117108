"""tools: headless commands (``addon/cli.py``), the round trip, previews and the exact-colour render recipe."""
