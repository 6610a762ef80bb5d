/* maths.h: the host's one home for mathematical constants and small helpers. */
#ifndef WL_MATHS_H
#define WL_MATHS_H
#define WL_PI 3.14159265358979323846
#endif
