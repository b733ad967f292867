# A point on the WGS-84 ellipsoid: latitude and longitude in degrees, altitude in metres.
float64 latitude
float64 longitude
float64 altitude
