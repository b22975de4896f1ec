#pragma once
/// @file
/// Forwarding header: the link graph, the sharing groups and the sensor models are in communication.hpp, which
/// this includes, so a program that includes team_maps.hpp for them builds unchanged. The map fusion types
/// (RobotMaps, TeamMaps) are internal to the library and not installed.

#include "copulacov/communication.hpp"
