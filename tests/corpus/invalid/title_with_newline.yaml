smcgen: 1
name: tank
title: "Tank */ int evil;\n#include <stdio.h>"
states: {h: 2.0}
input: {q: 1.0}
output: h
dynamics: {h: -0.5*h + q}
