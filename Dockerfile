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

# Without tokens the server binds to loopback only (unreachable from outside the container): pass MOTORMIND_OPERATOR_TOKEN
# (and optionally MOTORMIND_VIEWER_TOKEN) with `docker run -e ...`.
ENV MOTORMIND_HOST=0.0.0.0 \
    MOTORMIND_DATA_DIR=/data
VOLUME /data
EXPOSE 8000
CMD ["motormind", "serve"]
