"""Speed benchmarks that print numbers (``make bench``); not part of the library's public use."""
