"""Previews: the baked mesh wearing its texture beside the book's view."""
