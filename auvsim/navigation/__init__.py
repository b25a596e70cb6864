"""INS/DVL/depth navigation: strapdown mechanisation and the error-state EKF."""
