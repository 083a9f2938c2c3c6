# The reference device: portable C99 and POSIX, OpenSSL's libcrypto for the MAC.
#   make                 build build/fbdevice (the simulated HAL)
#   make SANITIZE=1      with AddressSanitizer and UBSan
#   make HAL=src/my_hal.c   a port's own HAL
CC ?= cc
HAL ?= src/fb_hal_sim.c
CFLAGS ?= -O2 -g
FB_CFLAGS = -std=c99 -Wall -Wextra -Wpedantic -ffp-contract=off -fno-fast-math
ifeq ($(SANITIZE),1)
FB_CFLAGS += -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
endif
SRC = src/fb_main.c src/fb_device.c src/fb_step.c src/fb_wire.c src/fb_clock_posix.c $(HAL)

build/fbdevice: $(SRC) src/*.h
	mkdir -p build
	$(CC) $(CFLAGS) $(FB_CFLAGS) -o $@ $(SRC) -lcrypto -lm

clean:
	rm -rf build
.PHONY: clean

build/fb_vectors: src/fb_vectors.c src/fb_step.c src/fb_wire.c src/*.h
	mkdir -p build
	$(CC) $(CFLAGS) $(FB_CFLAGS) -o $@ src/fb_vectors.c src/fb_step.c src/fb_wire.c -lcrypto -lm
