// report.html's 3-D viewer (twoview_cli/report/viewer.js, inlined by page.py).
//
// After the first paint with the tables (the load event, then the next frame) it runs the
// inlined three.js (inert text/plain until then, so that it delays neither the load event nor
// the first paint) and draws every .scene from its JSON script (scene3d.py's view): coloured
// points, line layers (camera frusta, the dashed baseline or camera path), the fit-to-view
// camera.  Marks for bench/html_open.py: twoview-start, twoview-library (three.js evaluated),
// twoview-rendered (every scene's first frame painted).
(function () {
  "use strict";
  const scenes = document.querySelectorAll(".scene");
  if (!scenes.length) return;
  const frame = () => new Promise(resolve => requestAnimationFrame(resolve));

  function bytes(b64) {
    const s = atob(b64), out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }

  // Two shader programs in all (each costs a compile in software WebGL): every dot is a
  // PointsMaterial with vertex colours, every line a LineBasicMaterial; dashes are geometry.
  function dots(xyz, rgb, size) {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.Float32BufferAttribute(xyz, 3));
    g.setAttribute("color", new THREE.Uint8BufferAttribute(rgb, 3, true));
    return new THREE.Points(g, new THREE.PointsMaterial(
      {size: size * devicePixelRatio, sizeAttenuation: false, vertexColors: true}));
  }

  function pointsLayer(p) {
    return dots(new Float32Array(bytes(p.xyz).buffer), bytes(p.rgb), p.size);
  }

  // Segments (x, y, z of both ends, flat) cut into dashes of length dash with gaps of gap.
  function dashes(segments, dash, gap) {
    const out = [];
    for (let i = 0; i < segments.length; i += 6) {
      const a = new THREE.Vector3().fromArray(segments, i), b = new THREE.Vector3().fromArray(segments, i + 3);
      const len = a.distanceTo(b);
      for (let s = 0; s < len; s += dash + gap) {
        const e = Math.min(s + dash, len);
        out.push(...a.clone().lerp(b, s / len).toArray(), ...a.clone().lerp(b, e / len).toArray());
      }
    }
    return out;
  }

  function lineLayer(l, radius) {
    const g = new THREE.BufferGeometry();
    const xyz = l.dashed ? dashes(l.segments, radius / 40, radius / 60) : l.segments;
    g.setAttribute("position", new THREE.Float32BufferAttribute(xyz, 3));
    const lines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({color: l.colour}));
    if (l.markers) {                           // a dot at each end of each segment
      const c = new THREE.Color(l.colour), n = l.segments.length / 3;
      const rgb = new Uint8Array(3 * n).map((_, i) => Math.round(255 * [c.r, c.g, c.b][i % 3]));
      lines.add(dots(l.segments, rgb, 6));
    }
    return lines;
  }

  // The legend: one checkbox per layer (unticked: hidden), a swatch of its colour.
  function legend(el, layers, render) {
    const box = document.createElement("div");
    box.className = "legend";
    for (const layer of layers) {
      const label = document.createElement("label"), tick = document.createElement("input");
      tick.type = "checkbox";
      tick.checked = true;
      tick.addEventListener("change", () => { layer.object.visible = tick.checked; render(); });
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = layer.colour;
      label.append(tick, swatch, layer.name);
      box.append(label);
    }
    el.append(box);
  }

  // Fit to view: the sphere of radius view.radius about view.target seen from view.direction.
  function placeCamera(camera, controls, view) {
    const target = new THREE.Vector3(...view.target);
    const half = THREE.MathUtils.degToRad(camera.fov / 2);
    const fit = Math.min(half, Math.atan(Math.tan(half) * camera.aspect));
    const dist = view.radius / Math.sin(fit);
    camera.up.set(...view.up);
    camera.position.copy(target).addScaledVector(new THREE.Vector3(...view.direction), dist);
    camera.near = dist / 1000;
    camera.far = dist + 100 * view.radius;
    camera.updateProjectionMatrix();
    controls.target.copy(target);
    controls.update();
    controls.saveState();                      // double-click: back to this view
  }

  function drawScene(el, fig) {
    // No multisampling: in software WebGL (SwiftShader) it put the first frame ~0.4 s later
    // (bench/README.md, bench_html.py), and square dots and thin lines hardly change without it.
    const renderer = new THREE.WebGLRenderer({antialias: false});
    renderer.outputColorSpace = THREE.LinearSRGBColorSpace;   // colours drawn as given (sRGB)
    renderer.setPixelRatio(devicePixelRatio);
    renderer.setSize(el.clientWidth, el.clientHeight);
    renderer.setClearColor(0xffffff);
    const scene = new THREE.Scene(), layers = [];
    if (fig.points) layers.push({name: fig.points.name, colour: "#888", object: pointsLayer(fig.points)});
    for (const l of fig.lines)
      layers.push({name: l.name, colour: l.colour, object: lineLayer(l, fig.view.radius)});
    for (const layer of layers) scene.add(layer.object);
    const camera = new THREE.PerspectiveCamera(40, el.clientWidth / el.clientHeight);
    const controls = new THREE.OrbitControls(camera, renderer.domElement);
    const render = () => renderer.render(scene, camera);
    placeCamera(camera, controls, fig.view);
    controls.addEventListener("change", render);
    renderer.domElement.addEventListener("dblclick", () => controls.reset());
    new ResizeObserver(() => {               // also called once at the start: no change then
      const w = el.clientWidth, h = el.clientHeight, now = renderer.getSize(new THREE.Vector2());
      if (!w || !h || (w === now.x && h === now.y)) return;
      renderer.setSize(w, h);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
      render();
    }).observe(el);
    el.append(renderer.domElement);
    legend(el, layers, render);
    render();
    el.view3d = {renderer, scene, camera, controls, layers,
                 points: fig.points ? layers[0].object : null};
  }

  async function draw() {
    performance.mark("twoview-start");
    const lib = document.createElement("script");
    lib.textContent = document.getElementById("three-js").textContent;
    document.head.appendChild(lib);
    THREE.ColorManagement.enabled = false;     // the page's colours are sRGB, used as they are
    performance.mark("twoview-library");
    await frame();                             // draw at the start of a frame ...
    for (const el of scenes) {
      drawScene(el, JSON.parse(document.getElementById(el.dataset.figure).textContent));
      el.dataset.rendered = "1";
    }
    await frame();                             // ... and mark once that frame has been painted
    performance.mark("twoview-rendered");
    document.body.dataset.scenes = "rendered";
  }

  const fail = e => { window.__twoviewFailed = true;
                      console.error("twoview: the 3-D view failed: " + e); };
  const later = () => requestAnimationFrame(() => setTimeout(() => draw().catch(fail), 0));
  if (document.readyState === "complete") later(); else window.addEventListener("load", later);
})();
