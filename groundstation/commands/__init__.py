"""The groundstation command's sub-commands, one module per group; groundstation.cli puts them together."""
