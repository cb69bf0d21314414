# MotorMind service image: simulation + oracle backend by default, offscreen rendering via EGL (Mesa).
FROM python:3.11-slim-bookworm

RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 libosmesa6 \
 && rm -rf /var/lib/apt/lists/*

ENV MUJOCO_GL=egl \
    PYTHONUNBUFFERED=1

WORKDIR /app
COPY pyproject.toml README.md ./
COPY harness harness
COPY sim sim
COPY hardware hardware
COPY server server
COPY web web
RUN pip install --no-cache-dir .

EXPOSE 8000
CMD ["motormind", "run", "put_ketchup_in_basket", "--backend", "oracle", "--seed", "0"]
