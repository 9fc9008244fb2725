"""What tarek keeps between runs: the content-addressed cache of builds, and memoized results."""
