"""sotnav: command-line entry points and end-to-end applications built on the sotnav packages."""
