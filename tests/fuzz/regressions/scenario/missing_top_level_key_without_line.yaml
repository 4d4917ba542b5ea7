robot: 3
