"""Interfaces to the outside: NMEA 0183 over UDP (hardware in the loop) and FMI export."""
