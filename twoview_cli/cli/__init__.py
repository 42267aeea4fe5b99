"""The thin click layer: parse options, call the library, print, map errors to exit codes."""
