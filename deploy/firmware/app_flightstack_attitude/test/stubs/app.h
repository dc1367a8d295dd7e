/* Host stub of crazyflie-firmware's src/modules/interface/app.h. Used by build-check.sh. */
#pragma once

void appInit();
void appMain();
