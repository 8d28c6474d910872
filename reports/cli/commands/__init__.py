"""The sub-commands of the command line, one module each: HELP, add_arguments, run."""
