"""The banana screen: its feed, the paper's presets and the scene builder, the screen's run loop and dataset, and Eq. 10 (sieving time and screening efficiency)."""
