"""Clients of the Magic Mirror services: python/ (SDK + CLI) and web/ (the browser client)."""
