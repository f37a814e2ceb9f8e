<scene version="3.0.0">
    <default name="spp" value="64"/>
    <!-- An area emitter whose radiance is an sRGB bitmap (bilinear), and one whose
         radiance is a checkerboard, over a diffuse floor. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, -3.2, 2.2" target="0, 0, 0.4" up="0, 0, 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
            <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.8" y="0.5"/><rotate x="1" angle="120"/><translate z="1.1"/></transform>
        <emitter type="area">
            <texture type="bitmap" name="radiance"><string name="filename" value="pattern.png"/></texture>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.3"/><rotate y="1" angle="200"/><translate x="1.2" y="0.6" z="0.8"/></transform>
        <emitter type="area">
            <texture type="checkerboard" name="radiance">
                <rgb name="color0" value="0.9, 0.2, 0.1"/><rgb name="color1" value="0.1, 0.3, 0.9"/>
            </texture>
        </emitter>
    </shape>
</scene>
