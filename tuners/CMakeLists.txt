# tuners/: the Tuner interface and its implementations (next issue).
