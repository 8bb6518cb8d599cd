// clearroute: one colour (the car).

precision highp float;
precision highp int;

uniform highp uvec4 uColor;  // RGBA 0..255
layout(location = 0) out highp uvec4 oColor;

void main() { oColor = uColor; }
