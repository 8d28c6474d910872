"""The sections of the design report, each a function (ctx) -> (blocks, data)."""
