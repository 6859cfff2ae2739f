# (filled by the streaming work)
