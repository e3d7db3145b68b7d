"""Command-line interface (``meteor-anim``)."""
