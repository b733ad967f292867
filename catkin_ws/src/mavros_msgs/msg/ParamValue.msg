# A parameter value: integer parameters use `integer`, real ones `real`.
int64 integer
float64 real
