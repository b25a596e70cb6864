"""Acceleration estimators: the interface, least squares, the CNN-LSTM and the hybrid (torch lives here)."""
